"""SimXR as a registered method (:mod:`simxr_bench.policies.registry`): its own options
of ``train simxr``, how they make its network, its help."""

from __future__ import annotations

from dataclasses import dataclass

from ..inputs import input_fields
from ..options import OptionConflict, option
from ..registry import MethodSpec, register
from .config import SimXRConfig
from .model import SimXRNet, parameter_count
from .policy import SimXRPolicy


@dataclass(frozen=True)
class SimXRTrainOptions:
    """``train simxr``'s own options (the shared ones: :class:`~simxr_bench.train.student.StudentOptions`)."""

    teacher_residual: float = option(0.3, kind="float", low=0.0)
    """The teacher's residual force bound (x body weight: the tracking teacher's, or the controller's under a
    residual teacher), which the student's predicted residual keeps to too; 0: none, and the student predicts PD
    targets only (a ppo teacher applies none: give 0 with it).
    """
    gru: bool = option(kind="flag")
    """A 512-unit GRU after the MLP (Table A.4)."""
    no_distill: bool = option(kind="flag")
    """Ablation: no teacher; PPO with PHC's imitation reward trains the same network, with the same residual action
    held to --teacher-residual (--lr 3e-4 unless given).
    """
    teacher_mix: float = option(0.0, kind="float", low=0.0, high=1.0)
    """DAgger's β of the first epoch: the chance that a step is driven by the teacher instead of the student (0:
    the student from the first step, as SimXR).
    """
    lr: float | None = option(None, kind="float", low=0.0, low_open=True)
    """Adam learning rate [distillation: 5e-4 (SimXR); --no-distill: 3e-4]."""


def _check(shared, own: SimXRTrainOptions, given: frozenset[str]) -> None:
    if not own.no_distill:
        return
    if own.teacher_mix > 0 or shared.teacher_mix_samples > 0:
        raise OptionConflict("--teacher-mix needs a teacher; drop it with --no-distill")
    if shared.teacher != "tracking":
        raise OptionConflict("--teacher names the teacher to distil from; drop it with --no-distill")


def _network(shared, own: SimXRTrainOptions, views: int, image_size: tuple[int, int], vision: dict) -> SimXRConfig:
    return SimXRConfig(
        **input_fields(shared, views, image_size, vision),
        gru=own.gru,
        residual=own.teacher_residual > 0,
        residual_bound=own.teacher_residual,
    )


def _trainer(own: SimXRTrainOptions) -> str:
    if own.no_distill:
        return "simxr_bench.train.ppo_student:StudentPPOTrainer"
    return "simxr_bench.train.distill:DistillTrainer"


def _describe(trainer, shared, own: SimXRTrainOptions, vision: str) -> str:
    count, mb = parameter_count(trainer.model)
    views, (h, w) = trainer.student_config.views, trainer.student_config.image_size
    taught = (
        "no teacher (--no-distill)"
        if own.no_distill
        else f"teacher {shared.teacher} (residual bound {own.teacher_residual:g})"
    )
    return (
        f"SimXR student: {count:,} parameters, {mb:.1f} MB (paper: 59.7 MB); {vision}, {views} views of {w}x{h}; "
        f"{taught}; {len(trainer.train_seqs)} training sequences; starting at epoch {trainer.epoch}"
    )


TRAIN_HELP = """Distil the SimXR student from the teacher by DAgger on a rendered dataset.

The student's action drives the simulation from the first epoch (unless
--teacher-mix lets the teacher drive a share of the early steps); the teacher
labels every state it visits; hard-negative mining re-weights the training
sequences after each evaluation. Kill it at any time: the same command resumes
from the last checkpoint.

\b
Examples:
  simxr-bench train simxr --dataset data/quest2 --out runs/simxr
  simxr-bench train simxr --dataset data/quest2 --out runs/cpu --backbone small --envs 16 --minibatch 256
  simxr-bench train simxr --dataset data/quest2 --out runs/novis --no-vision
  simxr-bench train simxr --dataset data/quest2 --out runs/frozen --encoder runs/encoder --mlp cpu
"""

EVAL_HELP = """Evaluate a trained SimXR student: every sequence of the split from its first frame.

{entry}

\b
Examples:
  simxr-bench eval simxr --checkpoint runs/simxr --dataset data/quest2 --out runs/simxr/test.json
  simxr-bench eval simxr --checkpoint runs/simxr_aria --dataset data/adt --out runs/simxr_aria/adt.json
  simxr-bench eval simxr --checkpoint runs/simxr_aria --headset-trajectory mps/trajectory --out walk.json
"""

SPEC = register(
    MethodSpec(
        name="simxr",
        summary="SimXR: images + headset -> PD targets, distilled from a teacher by DAgger",
        config=SimXRConfig,
        build_model=SimXRNet,
        build_policy=SimXRPolicy,
        train_options=SimXRTrainOptions,
        train_help=TRAIN_HELP,
        eval_help=EVAL_HELP,
        hooks={
            "check": _check,
            "network_config": _network,
            "trainer": _trainer,
            "describe": _describe,
            "title": "simxr",
        },
    )
)
