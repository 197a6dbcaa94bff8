"""Which training clips the residual imitator fails: the evaluation behind its hard negatives.

PHC's hard-negative mining (``update_soft_sampling_weight``) runs every training
sequence from its first frame with the current policy and counts the failures;
episode starts are then drawn towards the failed sequences
(:class:`~simxr_bench.rollout.sampler.SequenceSampler`). Here the policy's mean
action corrects the tracking controller (:func:`~.imitator.act_batch`), every clip
runs in its own environment of one batch, and a clip fails where SimXR's rule
stops it (the simulated headset more than 0.5 m from the reference's) or the
physics diverges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...sim.batched import BatchedEnv
from ...sim.hinges import NUM_HINGES
from ...sim.reference import ReferenceMotion
from ...sim.success import SIMXR_FALL
from ..ppo.policy import ActorCritic
from .config import ResidualConfig
from .imitator import ResidualControllers, act_batch


@dataclass(frozen=True)
class TrainingSetResult:
    """One pass over the training clips."""

    failed: list[str]  # names of the clips SimXR's rule stopped, sorted
    clips: int
    frames: int  # control steps simulated

    @property
    def success(self) -> float:
        return 1.0 - len(self.failed) / self.clips


class TrainingSetEvaluator:
    """Runs every clip of ``refs`` from frame 0, ``batch`` at a time, in ``workers``
    processes (0: this one); the environments are kept between passes."""

    def __init__(self, config: ResidualConfig, refs: dict[str, ReferenceMotion], batch: int, workers: int = 0):
        self.refs = refs
        self.names = sorted(refs)
        self.batch = max(1, min(batch, len(self.names)))
        self.env = BatchedEnv(self.batch, workers, termination=SIMXR_FALL)
        self.env.set_clips(refs)
        self.controllers = ResidualControllers(config, self.batch)

    def run(self, model: ActorCritic) -> TrainingSetResult:
        """Every clip once with ``model``'s mean corrections."""
        failed, frames = [], 0
        for begin in range(0, len(self.names), self.batch):
            chunk = self.names[begin : begin + self.batch]
            ids = list(range(len(chunk)))
            for i, name in zip(ids, chunk):
                self.controllers.reset(i, self.refs[name].skeleton)
            step = self.env.reset(ids, chunk, [0] * len(chunk))
            targets = np.zeros((self.batch, NUM_HINGES))
            residuals = np.zeros((self.batch, 6))
            while True:
                live = [i for i in ids if not step.done[i]]
                if not live:
                    break
                states = [step.state.index(i) for i in live]
                refs_next = [self.refs[chunk[i]].frame(int(step.frame[i]) + 1) for i in live]
                act = act_batch(model, self.controllers, states, refs_next, live)
                targets[live], residuals[live] = act.pd_targets, act.residual
                step = self.env.step(targets, residuals)
                frames += len(live)
            failed += [chunk[i] for i in ids if step.terminated[i]]
        return TrainingSetResult(sorted(failed), len(self.names), frames)

    def close(self) -> None:
        self.env.close()
