"""Evaluation: imitators and methods tabulated with the metrics (their rollouts: :mod:`simxr_bench.rollout`)."""
