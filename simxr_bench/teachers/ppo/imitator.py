"""The trained PPO policy behind the :class:`~simxr_bench.teachers.base.Imitator` interface."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...sim.features import imitation_observation
from ...sim.humanoid import Humanoid
from ...sim.reference import TargetFrame
from ...sim.state import SimState
from ..base import Action, Imitator
from .policy import Checkpoint, pd_targets


class PPOImitator(Imitator):
    """Deterministic (mean) actions of a checkpoint; no residual force."""

    name = "ppo"

    def __init__(self, checkpoint: Checkpoint, humanoid: Humanoid | None = None):
        self.checkpoint = checkpoint
        self.model = checkpoint.model.eval()
        self.humanoid = humanoid

    @classmethod
    def load(cls, path: str | Path, humanoid: Humanoid | None = None) -> PPOImitator:
        return cls(Checkpoint.load(path), humanoid)

    def act(self, state: SimState, reference_next: TargetFrame) -> Action:
        obs = imitation_observation(state, reference_next)[None].astype(np.float32)
        action = self.model.act(obs, deterministic=True)[0][0].astype(np.float64)
        return Action(pd_targets(self.checkpoint.config, action, reference_next.plan_qpos))
