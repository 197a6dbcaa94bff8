"""PHC's imitation task on a batched environment, as the imitators' trainers pose it.

* :func:`step_observation`: PHC's 934-d observation (:mod:`simxr_bench.sim.features`,
  heading frame) of each environment's state towards its next reference frame;
* :func:`step_reward`: PHC's reward (:mod:`.reward`) of the state each environment
  reached against its reference frame, with the actuators' power penalty;
* :class:`EpisodeStarts`: seeded episode starts, a clip of the training set (uniform,
  or drawn by a :class:`~simxr_bench.rollout.sampler.SequenceSampler`: hard negatives) and
  a frame of it (uniform, at least 10 frames before the clip's end).
"""

from __future__ import annotations

import numpy as np

from simxr_data.randomness import rng_for

from ...rollout.sampler import SequenceSampler
from ...sim.batched import BatchStep
from ...sim.features import imitation_observation
from .reward import imitation_reward


def step_observation(step: BatchStep) -> np.ndarray:
    """Observations [N, 934] (float32) of a batch's states towards ``step.ref_next``."""
    return imitation_observation(step.state, step.ref_next).astype(np.float32)


def step_reward(step: BatchStep) -> np.ndarray:
    """PHC's reward [N] of a batch's states against ``step.ref`` (power penalty included)."""
    s, r = step.state, step.ref
    return imitation_reward(
        s.body_pos,
        s.body_rot,
        s.body_linvel,
        s.body_angvel,
        r.body_pos,
        r.body_rot,
        r.body_linvel,
        r.body_angvel,
        step.power,
    )


class EpisodeStarts:
    """Episode starts drawn one by one: draw ``k`` comes from ``rng_for(seed, key, k)``,
    so a run is repeatable and a resumed run (``drawn`` = draws so far) goes on with
    the same sequence. With ``sampler`` (over the same names) the clip is the sampler's
    draw; without, uniform."""

    def __init__(
        self, lengths: dict[str, int], seed: int, key: str, drawn: int = 0, sampler: SequenceSampler | None = None
    ):
        if not lengths:
            raise ValueError("no training clips")
        self.names = sorted(lengths)
        self.lengths = dict(lengths)
        self.seed, self.key = seed, key
        self.drawn = drawn
        if sampler is not None and sampler.sequences != self.names:
            raise ValueError("the sampler draws other clips than the training set's")
        self.sampler = sampler

    def draw(self, count: int) -> tuple[list[str], list[int]]:
        """``count`` (clip name, start frame) pairs."""
        names, frames = [], []
        for _ in range(count):
            rng = rng_for(self.seed, self.key, self.drawn)
            self.drawn += 1
            if self.sampler is None:
                name = self.names[int(rng.integers(len(self.names)))]
            else:
                name = self.sampler.draw(rng)
            frames.append(int(rng.integers(0, max(self.lengths[name] - 10, 1))))
            names.append(name)
        return names, frames
