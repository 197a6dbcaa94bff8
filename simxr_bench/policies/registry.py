"""Every controller by name: the privileged teachers and the methods.

Teachers (:class:`~simxr_bench.teachers.base.Imitator`, they read the
reference): ``tracking`` (inverse dynamics with a bounded residual force, no
training), ``ppo`` and ``residual`` (checkpoints of ``simxr-bench train imitator
--kind ppo`` / ``--kind residual``: a PPO policy alone, or learned corrections over
the tracking controller). A trained teacher is named with its checkpoint,
``residual:PATH`` (:func:`make_teacher`, :func:`split_teacher_name`), wherever a
teacher is named (:func:`parse_teacher_name` checks a name, :func:`resolve_teacher`
what a command is given).
Methods (:class:`~simxr_bench.policies.base.Policy`, they read only the
headset): ``simxr`` and ``kinpoly_v`` (its predicted pose tracked by the tracking
teacher; UnrealEgo, evaluated without simulation, is not registered). A method's folder
under ``simxr_bench/policies/<name>/`` holds its configuration dataclass, its
model and its policy; :func:`load_policy` rebuilds a trained one from its
checkpoint.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from simxr_data.errors import InputError

from ..checkpoint import TrainingCheckpoint, checkpoint_file, load_checkpoint


@dataclass(frozen=True)
class Entry:
    name: str
    kind: str  # "teacher" | "method"
    summary: str
    build: Callable  # teacher: (humanoid, **options) -> Imitator; method: (checkpoint) -> Policy
    trained: bool = False  # a teacher built from a checkpoint, named with it: NAME:PATH


def _tracking(humanoid=None, residual_bound: float = 0.1, gains=None, checkpoint=None):
    from ..teachers.tracking import TrackingController, TrackingGains

    return TrackingController(humanoid, residual_bound, gains or TrackingGains())


def _ppo(humanoid=None, checkpoint: str | None = None, **_):
    from ..teachers.ppo.imitator import PPOImitator

    if not checkpoint:
        raise ValueError("the ppo teacher needs a checkpoint (simxr-bench train imitator)")
    return PPOImitator.load(checkpoint, humanoid)


def _residual(humanoid=None, checkpoint: str | None = None, residual_bound: float | None = None, **_):
    from ..teachers.residual.imitator import ResidualImitator

    if not checkpoint:
        raise ValueError(
            "the residual teacher needs a checkpoint: residual:PATH (simxr-bench train imitator --kind residual)"
        )
    return ResidualImitator.load(checkpoint, humanoid, residual_bound)


def _simxr(ckpt: TrainingCheckpoint):
    from .simxr.config import SimXRConfig
    from .simxr.model import SimXRNet
    from .simxr.policy import SimXRPolicy

    model = SimXRNet(SimXRConfig.from_dict(ckpt.config))
    model.load_state_dict(ckpt.model)
    return SimXRPolicy(model)


def _kinpoly_v(ckpt: TrainingCheckpoint):
    from .kinpoly_v.config import KinPolyVConfig
    from .kinpoly_v.model import KinPolyNet
    from .kinpoly_v.policy import KinPolyVPolicy

    model = KinPolyNet(KinPolyVConfig.from_dict(ckpt.config))
    model.load_state_dict(ckpt.model)
    return KinPolyVPolicy(model)


REGISTRY: dict[str, Entry] = {
    e.name: e
    for e in (
        Entry(
            "tracking", "teacher", "inverse-dynamics tracking with a bounded residual force (no training)", _tracking
        ),
        Entry("ppo", "teacher", "PPO imitator on PHC's observation (simxr-bench train imitator)", _ppo, True),
        Entry(
            "residual",
            "teacher",
            "learned corrections over the tracking controller (simxr-bench train imitator --kind residual)",
            _residual,
            True,
        ),
        Entry("simxr", "method", "SimXR: images + headset -> PD targets, distilled from a teacher by DAgger", _simxr),
        Entry(
            "kinpoly_v",
            "method",
            "KinPoly-v: images + headset -> next kinematic pose and velocity, tracked by the teacher",
            _kinpoly_v,
        ),
    )
}


def entry(name: str, kind: str | None = None) -> Entry:
    if name not in REGISTRY or (kind and REGISTRY[name].kind != kind):
        names = sorted(n for n, e in REGISTRY.items() if kind is None or e.kind == kind)
        raise ValueError(f"unknown {kind or 'controller'} {name!r}; choose one of {names}")
    return REGISTRY[name]


SHIPPED = "shipped"  # residual:shipped, the checkpoint that comes with the package


def shipped_checkpoint(kind: str) -> str:
    """The path of the checkpoint of ``kind`` that ships with the package (the residual
    imitator's, trained as docs/simulation.md says); a ValueError for any other kind."""
    if kind != "residual":
        raise ValueError(f"no checkpoint of {kind!r} ships with the package (only residual:{SHIPPED})")
    from importlib.resources import files

    return str(files("simxr_bench.teachers.residual") / "data" / "cmu_builtin.pt")


def split_teacher_name(name: str) -> tuple[str, str | None]:
    """(kind, checkpoint path or None) of a teacher's name: ``tracking``, ``residual:PATH``,
    ``residual:shipped`` (:func:`shipped_checkpoint`)."""
    kind, sep, path = name.partition(":")
    path = (path or None) if sep else None
    return kind, shipped_checkpoint(kind) if path == SHIPPED else path


def teacher_forms() -> str:
    """The teacher names the registry accepts, for messages: ``tracking, ppo:PATH or residual:PATH``."""
    forms = [f"{n}:PATH" if e.trained else n for n, e in REGISTRY.items() if e.kind == "teacher"]
    return ", ".join(forms[:-1]) + " or " + forms[-1]


def parse_teacher_name(name: str) -> tuple[str, str | None]:
    """(kind, checkpoint path or None) of a teacher's name, checked against the registry
    without reading any file: ``tracking``, or a trained teacher with its checkpoint,
    ``ppo:PATH`` or ``residual:PATH``. Anything else is a one-line ValueError that names
    the forms accepted."""
    kind, path = split_teacher_name(name)
    found = REGISTRY.get(kind)
    if found is None or found.kind != "teacher":
        problem = "is not a teacher"
    elif found.trained and path is None:
        problem = f"needs its checkpoint, {kind}:PATH"
    elif not found.trained and path is not None:
        problem = "takes no checkpoint"
    else:
        return kind, path
    raise ValueError(f"{name!r} {problem}; give {teacher_forms()}")


def resolve_teacher(name: str, what: str = "teacher") -> str:
    """A teacher's name as a run saves it: checked (:func:`parse_teacher_name`), its
    checkpoint path made absolute (so that the run resumes and evaluates from any folder),
    and the teacher built once, so that a missing or unfitting checkpoint is a one-line
    :class:`~simxr_data.errors.InputError` here, before any worker starts. A bad name is
    an InputError too, ``what: <problem>`` (``what``: the option that gave it)."""
    try:
        kind, path = parse_teacher_name(name)
    except ValueError as exc:
        raise InputError(None, f"{what}: {exc}") from None
    if path is None:
        return kind
    resolved = f"{kind}:{Path(path).expanduser().resolve()}"
    make_teacher(resolved)
    return resolved


def make_teacher(name: str, humanoid=None, **options):
    """A teacher imitator by name (``options``: residual_bound, gains, checkpoint); a trained
    teacher's name may carry its checkpoint, ``residual:PATH`` or ``ppo:PATH``. A checkpoint
    that is missing or unreadable is a one-line :class:`~simxr_data.errors.InputError`."""
    kind, path = split_teacher_name(name)
    if path is not None:
        options = {**options, "checkpoint": path}
    return entry(kind, "teacher").build(humanoid, **options)


def load_policy(path: str | Path, method: str | None = None):
    """(policy, checkpoint) of a trained method's checkpoint file or run folder."""
    ckpt = load_checkpoint(path, method)
    try:
        return entry(ckpt.method, "method").build(ckpt), ckpt
    except (RuntimeError, TypeError, ValueError) as exc:  # weights or config of another network
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(
            checkpoint_file(path),
            f"does not fit this toolkit's {ckpt.method} network (written by another version?): {first}",
        ) from None
