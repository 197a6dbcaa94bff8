"""KinPoly-v as a registered method (:mod:`simxr_bench.policies.registry`): its own options
of ``train kinpoly-v``, how they make its network, its help."""

from __future__ import annotations

from dataclasses import dataclass

from ..inputs import input_fields
from ..options import option
from ..registry import MethodSpec, register
from ..simxr.model import parameter_count
from .config import KinPolyVConfig
from .model import KinPolyNet
from .policy import KinPolyVPolicy


@dataclass(frozen=True)
class KinPolyVTrainOptions:
    """``train kinpoly-v``'s own options (the shared ones: :class:`~simxr_bench.train.student.StudentOptions`)."""

    teacher_residual: float = option(0.3, kind="float", low=0.0)
    """The teacher's residual force bound (x body weight: the tracking teacher's, or the controller's under a
    residual teacher); 0: none.
    """
    teacher_mix: float = option(0.0, kind="float", low=0.0, high=1.0)
    """Share of the first epoch's steps tracked towards the true next frame instead of the prediction (a warm-up;
    0: the prediction always, as KinPoly).
    """
    lr: float = option(0.0005, kind="float", low=0.0, low_open=True)
    """Adam learning rate (SimXR's)."""


def _network(shared, own: KinPolyVTrainOptions, views: int, image_size: tuple[int, int], vision: dict):
    return KinPolyVConfig(
        **input_fields(shared, views, image_size, vision),
        teacher=shared.teacher,
        teacher_residual=own.teacher_residual,
    )


def _describe(trainer, shared, own: KinPolyVTrainOptions, vision: str) -> str:
    count, mb = parameter_count(trainer.model)
    views, (h, w) = trainer.student_config.views, trainer.student_config.image_size
    return (
        f"KinPoly-v: {count:,} parameters, {mb:.1f} MB (paper: 98.9 MB); {vision}, {views} views of {w}x{h}; "
        f"teacher {shared.teacher} (residual bound {own.teacher_residual:g}); {len(trainer.train_seqs)} training "
        f"sequences; starting at epoch {trainer.epoch}"
    )


TRAIN_HELP = """Train KinPoly-v: SimXR's inputs -> the next kinematic pose and velocity, which the
teacher tracks in simulation.

Supervised on the reference's next frame (KinPoly's weights: root position and
rotation 50, joint rotations 1, velocities 1, body positions 10) at the states
the simulation visits while KinPoly-v drives the humanoid. Kill it at any time:
the same command resumes from the last checkpoint.

\b
Examples:
  simxr-bench train kinpoly-v --dataset data/quest2 --out runs/kinpoly_v
  simxr-bench train kinpoly-v --dataset data/quest2 --out runs/kp-cpu --backbone small --minibatch 256
"""

EVAL_HELP = """Evaluate a trained KinPoly-v closed loop: every sequence of the split from its first
frame, each predicted pose tracked by the teacher in simulation.

{entry}

\b
Examples:
  simxr-bench eval kinpoly-v --checkpoint runs/kinpoly_v --dataset data/quest2 --out runs/kinpoly_v/test.json
  simxr-bench eval kinpoly-v --checkpoint runs/kinpoly_v_aria --dataset data/adt --out runs/kinpoly_v_aria/adt.json
  simxr-bench eval kinpoly-v --checkpoint runs/kinpoly_v_aria --headset-trajectory mps/trajectory --out walk.json
"""

SPEC = register(
    MethodSpec(
        name="kinpoly_v",
        summary="KinPoly-v: images + headset -> next kinematic pose and velocity, tracked by the teacher",
        config=KinPolyVConfig,
        build_model=KinPolyNet,
        build_policy=KinPolyVPolicy,
        train_options=KinPolyVTrainOptions,
        train_help=TRAIN_HELP,
        eval_help=EVAL_HELP,
        hooks={
            "network_config": _network,
            "trainer": lambda own: "simxr_bench.train.kinpoly_v:KinPolyVTrainer",
            "describe": _describe,
            "title": "KinPoly-v",
            "progress": "kinpoly-v",
        },
    )
)
