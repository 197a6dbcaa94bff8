"""The training entry of the simulated students (SimXR, KinPoly-v, and any method trained
in simulation from a teacher): their shared options, the frozen encoder's, and the job.

The method's spec (:class:`~simxr_bench.policies.registry.MethodSpec`) adds its own
options (``train_options``) and these hooks:

* ``network_config(shared, own, views, image_size, vision)`` -> its model's
  configuration (``vision``: the backbone, norm, mlp and frozen encoder fields);
* ``trainer(own)`` -> the trainer class (``"module:attribute"``): the DAgger trainer
  (:class:`~.distill.DistillTrainer`) or a subclass; its ``config_type`` is its loop's
  configuration, filled from the shared options and those of the method's own options
  it has fields for (``lr`` left at None keeps the configuration's default);
* ``check(shared, own, given)`` (optional): refuse options that do not go together
  (:class:`~simxr_bench.policies.options.OptionConflict`);
* ``describe(trainer, shared, own, vision)`` -> the line printed before training;
* ``progress`` (optional): the progress bar's title (default: the trainer's objective).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

from ..discovery import resolve
from ..policies.encoder.file import PretrainedEncoder, load_encoder
from ..policies.options import OptionConflict, option, ray_field
from ..policies.registry import MethodSpec
from ..policies.simxr.config import LATENTS, parse_mlp
from ..sensors import SensorStream
from ..teachers.registry import resolve_teacher
from .run import RunOptions, TrainJob


def _teacher(value: str) -> str:
    return resolve_teacher(value, "--teacher")


@dataclass(frozen=True)
class StudentOptions(RunOptions):
    """The options of every simulated student's ``train`` command."""

    encoder: Path | None = option(None, kind="path")  # noqa: RUF009
    """A pose-pretrained encoder (run folder or checkpoint of simxr-bench train encoder), kept frozen: its backbone
    and norm are the student's, and the latent of every training frame is computed once into RUN/latents.npz
    (checked against the dataset and the encoder on every start). Default: the backbone trains end to end (the
    paper's).
    """
    encoder_latent: str = option("features", kind="choice", choices=LATENTS)
    """With --encoder, what the student takes from the images: features (the backbone's pooled features, as SimXR
    takes them) or joints (the encoder's 24 joint estimates in the headset frame, from its linear head, standardised
    over the training frames).
    """
    mlp: tuple[int, ...] = option("paper", parse=parse_mlp, metavar="paper|cpu|W1,W2,...")
    """The trunk's hidden widths: paper (2048,1536,1024,1024,512,512), cpu (512,256: sized for the 2-core CPU scale
    over cached latents, not the paper's) or a list.
    """
    teacher: str = option("tracking", metavar="NAME[:CHECKPOINT]", parse=_teacher)
    """Privileged imitator: labels the student's states (simxr) or tracks each predicted pose (kinpoly-v).
    tracking: the inverse-dynamics teacher (no training); ppo:PATH or residual:PATH: a checkpoint of simxr-bench
    train imitator --kind ppo / --kind residual (a residual teacher's controller runs at --teacher-residual;
    KinPoly-v's evaluation reads the checkpoint again).
    """
    backbone: str = option("resnet18", kind="choice", choices=("resnet18", "small", "keypoints"))
    """resnet18: the paper's (GroupNorm); small: a narrow CNN for CPU work, not the paper's; keypoints: the
    small CNN ending in a spatial softmax (where each feature lies in the image)."""
    norm: str = option("group", kind="choice", choices=("group", "batch"))
    """Backbone normalisation (batch: the paper's BN ablation)."""
    no_vision: bool = option(kind="flag")
    """Ablation: image latent zeros, backbone not run."""
    no_headset: bool = option(kind="flag")
    """Ablation: no headset feature."""
    headset_feature: str = option("code24", kind="choice", choices=("code24", "paper9"))
    """code24: SimXR's code (24-d); paper9: the paper's 9-d form."""
    no_hard_negatives: bool = option(kind="flag")
    """Uniform sequence sampling throughout."""
    teacher_mix_epochs: int = option(0, kind="int", low=0)
    """Epochs over which --teacher-mix falls linearly to 0 (where --teacher-mix-samples is 0)."""
    teacher_mix_samples: int = option(0, kind="int", low=0)
    """Simulation samples over which --teacher-mix falls linearly to 0: a schedule that stays the same whatever
    --envs and --horizon are.
    """
    epochs: int = option(100, kind="int", low=1)
    """Epochs (each: envs x horizon samples), where --samples is 0."""
    samples: int = option(0, kind="int", low=0)
    """Sample budget: train until this many simulation samples (rounded up to whole epochs); 0: --epochs. Runs
    compared in one table should share it (simxr-bench report marks those that do not).
    """
    envs: int = option(16, kind="int", low=1)
    """Environments."""
    horizon: int = option(32, kind="int", low=1)
    """Steps per environment per epoch."""
    mini_epochs: int = option(6, kind="int", low=1)
    """Passes over each epoch's samples."""
    minibatch: int = option(1024, kind="int", low=1)
    """Samples per Adam step."""
    replay: int = option(0, kind="int", low=0)
    """Samples of the aggregated data (DAgger's) to train on (0: the latest epoch only, as SimXR); at CPU scale a
    few 10,000 learn far faster.
    """
    eval_every: int = option(10, kind="int", low=0)
    """Epochs between evaluations on the training sequences (hard negatives; 0: never)."""
    eval_sequences: int = option(0, kind="int", low=0)
    """Training sequences run at each evaluation: a seeded draw of this many, new at each evaluation (0: every
    one). Hard-negative mining counts the failures of those run; runs compared in one table should share it.
    """
    checkpoint_every: int = option(5, kind="int", low=1)
    """Epochs between checkpoints."""
    workers: int = option(2, kind="int", low=0)
    """Simulation processes (0: in this one)."""
    ray: str | None = ray_field()
    max_minutes: float | None = option(None, kind="float", low=0.0, low_open=True)
    """Stop (with a checkpoint) once this much wall time has passed; re-run to go on. A run stopped so is
    incomplete: its evaluation says so and the report keeps it out of the orderings.
    """


@dataclass(frozen=True)
class Vision:
    """The network fields the vision options set, and the encoder's file (None: end to end)."""

    backbone: str
    norm: str
    mlp: tuple[int, ...]
    frozen_encoder: str
    encoder: PretrainedEncoder | None
    latent: str = "features"

    def fields(self) -> dict:
        return {
            "backbone": self.backbone,
            "norm": self.norm,
            "mlp": self.mlp,
            "frozen_encoder": self.frozen_encoder,
            "latent": self.latent,
        }

    def describe(self, no_vision: bool) -> str:
        if no_vision:
            return "no backbone (--no-vision)"
        if self.encoder is None:
            return f"backbone {self.backbone}, end to end"
        takes = ", its joint estimates" if self.latent == "joints" else ""
        return (
            f"backbone {self.backbone}, frozen, pose-pretrained{takes} ({self.encoder.path}, "
            f"{self.frozen_encoder[:12]}...)"
        )


def student_vision(options: StudentOptions, given: frozenset[str]) -> Vision:
    """The options' network fields: with ``--encoder`` its backbone and norm (a different
    ``--backbone`` or ``--norm`` given too is an :class:`OptionConflict`, as is ``--no-vision``)."""
    o = options
    if o.encoder is None:
        if "encoder_latent" in given and o.encoder_latent != "features":
            raise OptionConflict(f"--encoder-latent {o.encoder_latent} reads a frozen encoder: give --encoder")
        return Vision(o.backbone, o.norm, o.mlp, "", None)
    if o.no_vision:
        raise OptionConflict("--encoder freezes the student's backbone; the --no-vision ablation runs none: drop one")
    pretrained = load_encoder(o.encoder)
    for name, value, theirs in (
        ("backbone", o.backbone, pretrained.config.backbone),
        ("norm", o.norm, pretrained.config.norm),
    ):
        if name in given and value != theirs:
            raise OptionConflict(f"--{name} {value}: the encoder {o.encoder} has {theirs}; drop --{name}")
    return Vision(
        pretrained.config.backbone, pretrained.config.norm, o.mlp, pretrained.sha256, pretrained, o.encoder_latent
    )


def loop_config(config_type: type, shared: StudentOptions, own) -> object:
    """The trainer's loop configuration of the options (module doc)."""
    s = shared
    values = {
        "epochs": s.epochs,
        "num_envs": s.envs,
        "horizon": s.horizon,
        "mini_epochs": s.mini_epochs,
        "minibatch": s.minibatch,
        "replay": s.replay,
        "eval_every": s.eval_every,
        "eval_sequences": s.eval_sequences,
        "checkpoint_every": s.checkpoint_every,
        "hard_negatives": not s.no_hard_negatives,
        "teacher_mix_epochs": s.teacher_mix_epochs,
        "teacher_mix_samples": s.teacher_mix_samples,
        "samples": s.samples,
        "teacher": s.teacher,
        "workers": s.workers,
        "ray": s.ray,
        "threads": s.threads,
        "device": s.device,
        "seed": s.seed,
        "feasible_only": s.feasible_only,
    }
    names = {f.name for f in fields(config_type)}
    if own is not None:
        values.update({f.name: getattr(own, f.name) for f in fields(own) if f.name in names})
    if values.get("lr") is None:
        values.pop("lr", None)
    return config_type(**values)


def train_student(spec: MethodSpec, shared: StudentOptions, own, given: frozenset[str]) -> TrainJob:
    """Prepare a simulated student's run (module doc)."""
    hooks = spec.hooks
    if "check" in hooks:
        hooks["check"](shared, own, given)
    stream = SensorStream(shared.dataset)
    views, h, w = stream.image_shape
    vision = student_vision(shared, given)
    network = hooks["network_config"](shared, own, views, (h, w), vision.fields())
    trainer_type = resolve(hooks["trainer"](own))
    trainer = trainer_type(
        stream, network, loop_config(trainer_type.config_type, shared, own), shared.out, vision.encoder
    )
    return TrainJob(
        banner=hooks["describe"](trainer, shared, own, vision.describe(shared.no_vision)),
        trainer=trainer,
        desc=hooks.get("progress") or trainer.training_objective,
        unit="epoch",
        total=trainer.config.total_epochs,
        initial=trainer.epoch,
        postfix=_Postfix(),
        summary=lambda ckpt: _summary(trainer, ckpt, shared.out),
    )


train_student.options = StudentOptions


class _Postfix:
    """The bar's postfix: samples/s, loss and the latest training Succ."""

    def __init__(self):
        self.succ = float("nan")

    def __call__(self, log: dict) -> dict[str, str]:
        if "train_succ" in log:
            self.succ = log["train_succ"]
        return {
            "samples_s": f"{log['samples_per_second']:.0f}",
            "loss": f"{log['loss']:.3f}",
            "succ": f"{100 * self.succ:.0f}%",
        }


def _summary(trainer, ckpt, out: Path) -> str:
    evals = [h for h in ckpt.history if "train_succ" in h]
    last = f"; last evaluation: Succ {100 * evals[-1]['train_succ']:.1f} % on the training sequences" if evals else ""
    budget = trainer.config.budget
    left = "" if ckpt.samples >= budget else f" (incomplete: budget {budget:,}; re-run to go on)"
    return f"{out}: epoch {ckpt.epoch}, {ckpt.samples:,} samples{left}{last}"
