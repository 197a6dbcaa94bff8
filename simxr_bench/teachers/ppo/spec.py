"""The PPO imitator as a registered teacher (:mod:`simxr_bench.teachers.registry`)."""

from __future__ import annotations

from ..registry import TeacherSpec, register
from .imitator import PPOImitator


def _build(humanoid=None, checkpoint: str | None = None, **_) -> PPOImitator:
    if not checkpoint:
        raise ValueError("the ppo teacher needs a checkpoint (simxr-bench train imitator)")
    return PPOImitator.load(checkpoint, humanoid)


SPEC = register(TeacherSpec("ppo", "PPO imitator on PHC's observation (simxr-bench train imitator)", _build, True))
