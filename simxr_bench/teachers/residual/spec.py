"""The residual imitator as a registered teacher (:mod:`simxr_bench.teachers.registry`)."""

from __future__ import annotations

from ..registry import TeacherSpec, register
from .imitator import ResidualImitator


def _build(humanoid=None, checkpoint: str | None = None, residual_bound: float | None = None, **_) -> ResidualImitator:
    if not checkpoint:
        raise ValueError(
            "the residual teacher needs a checkpoint: residual:PATH (simxr-bench train imitator --kind residual)"
        )
    return ResidualImitator.load(checkpoint, humanoid, residual_bound)


SPEC = register(
    TeacherSpec(
        "residual",
        "learned corrections over the tracking controller (simxr-bench train imitator --kind residual)",
        _build,
        True,
    )
)
