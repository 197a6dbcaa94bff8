"""Simulation: the MuJoCo humanoid, reference motions, the environment, features."""
