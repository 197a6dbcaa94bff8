"""Every teacher by name: the privileged imitators (they read the reference).

``tracking`` (inverse dynamics with a bounded residual force, no training), ``ppo``
and ``residual`` (checkpoints of ``simxr-bench train imitator --kind ppo`` /
``--kind residual``: a PPO policy alone, or learned corrections over the tracking
controller). A teacher registers itself where it is defined: a :class:`TeacherSpec`
passed to :func:`register` in its package's ``spec`` module
(``simxr_bench/teachers/<name>/spec.py``), which :func:`teachers` finds and imports on
first use (no hand-written list). The tracking controller is the one teacher that is a
module rather than a package; its spec is registered here.

A trained teacher is named with its checkpoint, ``residual:PATH`` (:func:`make_teacher`,
:func:`split_teacher_name`), wherever a teacher is named (:func:`parse_teacher_name`
checks a name, :func:`resolve_teacher` what a command is given). :class:`ImitatorSpec`
is the picklable recipe by which worker processes build their own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path

from simxr_data.errors import InputError

from ..checkpoint import load_checkpoint
from ..discovery import import_specs
from ..sim.humanoid import humanoid_for
from .base import Imitator
from .tracking import GAIN_PRESETS, TrackingController, TrackingGains


@dataclass(frozen=True)
class TeacherSpec:
    """A teacher: its name, one line for listings, how to build it and whether it is
    built from a checkpoint (then named with it: ``NAME:PATH``)."""

    name: str
    summary: str
    build: Callable[..., Imitator]  # (humanoid, **options) -> Imitator
    trained: bool = False


_TEACHERS: dict[str, TeacherSpec] = {}
_discovered = False


def register(spec: TeacherSpec) -> TeacherSpec:
    """Add ``spec`` (a teacher of the same name is replaced); returns it."""
    _TEACHERS[spec.name] = spec
    return spec


def teachers() -> dict[str, TeacherSpec]:
    """Every registered teacher by name, after importing the ``spec`` module of every
    package under :mod:`simxr_bench.teachers` once."""
    global _discovered
    if not _discovered:
        _discovered = True
        import_specs(__package__)
    return dict(_TEACHERS)


def _tracking(humanoid=None, residual_bound: float = 0.1, gains=None, checkpoint=None) -> Imitator:
    return TrackingController(humanoid, residual_bound, gains or TrackingGains())


register(TeacherSpec("tracking", "inverse-dynamics tracking with a bounded residual force (no training)", _tracking))


def teacher(name: str) -> TeacherSpec:
    """The registered teacher ``name``; a ValueError naming the teachers otherwise."""
    found = teachers()
    if name not in found:
        raise ValueError(f"unknown teacher {name!r}; choose one of {sorted(found)}")
    return found[name]


SHIPPED = "shipped"  # residual:shipped, the checkpoint that comes with the package


def shipped_checkpoint(kind: str) -> str:
    """The path of the checkpoint of ``kind`` that ships with the package (the residual
    imitator's, trained as docs/simulation.md says); a ValueError for any other kind."""
    if kind != "residual":
        raise ValueError(f"no checkpoint of {kind!r} ships with the package (only residual:{SHIPPED})")
    return str(files("simxr_bench.teachers.residual") / "data" / "cmu_builtin.pt")


def split_teacher_name(name: str) -> tuple[str, str | None]:
    """(kind, checkpoint path or None) of a teacher's name: ``tracking``, ``residual:PATH``,
    ``residual:shipped`` (:func:`shipped_checkpoint`)."""
    kind, sep, path = name.partition(":")
    path = (path or None) if sep else None
    return kind, shipped_checkpoint(kind) if path == SHIPPED else path


def teacher_forms() -> str:
    """The teacher names the registry accepts, for messages: ``tracking, ppo:PATH or residual:PATH``."""
    forms = [f"{n}:PATH" if t.trained else n for n, t in sorted(teachers().items(), key=_listing_order)]
    return ", ".join(forms[:-1]) + " or " + forms[-1]


def _listing_order(item: tuple[str, TeacherSpec]) -> tuple[bool, str]:
    return item[1].trained, item[0]  # the untrained one first, then by name


def parse_teacher_name(name: str) -> tuple[str, str | None]:
    """(kind, checkpoint path or None) of a teacher's name, checked against the registry
    without reading any file: ``tracking``, or a trained teacher with its checkpoint,
    ``ppo:PATH`` or ``residual:PATH``. Anything else is a one-line ValueError that names
    the forms accepted."""
    kind, path = split_teacher_name(name)
    found = teachers().get(kind)
    if found is None:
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


def make_teacher(name: str, humanoid=None, **options) -> Imitator:
    """A teacher imitator by name (``options``: residual_bound, gains, checkpoint); a trained
    teacher's name may carry its checkpoint, ``residual:PATH`` or ``ppo:PATH``. A checkpoint
    that is missing or unreadable is a one-line :class:`~simxr_data.errors.InputError`."""
    kind, path = split_teacher_name(name)
    if path is not None:
        options = {**options, "checkpoint": path}
    return teacher(kind).build(humanoid, **options)


@dataclass(frozen=True)
class ImitatorSpec:
    """A picklable recipe for an imitator (workers build their own).

    ``kind``: a registered teacher: "tracking" (the default teacher, ``residual_bound``
    x body weight), or "ppo" or "residual" with ``checkpoint`` (written by ``simxr-bench
    train imitator --kind ppo`` / ``--kind residual``; the residual imitator's controller
    runs at ``residual_bound``). :meth:`named` reads a teacher's name with its
    checkpoint, ``residual:PATH``.
    """

    kind: str = "tracking"
    residual_bound: float = 0.1
    checkpoint: str | None = None
    gains: TrackingGains = field(default_factory=TrackingGains)

    def build(self, humanoid=None) -> Imitator:
        return make_teacher(
            self.kind,
            humanoid or humanoid_for(),
            residual_bound=self.residual_bound,
            gains=self.gains,
            checkpoint=self.checkpoint,
        )

    @classmethod
    def named(cls, name: str, residual_bound: float = 0.1) -> ImitatorSpec:
        """The spec of a teacher's name, ``tracking``, ``ppo:PATH`` or ``residual:PATH``
        (:func:`parse_teacher_name`; a bad name is a ValueError)."""
        kind, checkpoint = parse_teacher_name(name)
        return cls(kind, residual_bound, checkpoint)

    def describe(self) -> str:
        """One line for tables: the tracking teacher's bound and gains, or for a trained
        imitator the kind its checkpoint holds (the checkpoint's ``method``, read from the
        file), the file and the residual force it applies."""
        if self.kind == "tracking":
            preset = next((n for n, kw in GAIN_PRESETS.items() if TrackingGains(**kw) == self.gains), None)
            return (
                f"tracking (inverse dynamics), residual bound {self.residual_bound:g} x body weight, "
                f"gains {preset or self.gains}"
            )
        kind, named = split_teacher_name(self.kind)
        path = self.checkpoint or named
        method = load_checkpoint(path).method if path else kind
        if method == "residual":
            return f"residual over tracking, residual bound {self.residual_bound:g} x body weight ({path})"
        if method == "ppo":
            return f"ppo ({path}), no residual force"
        return f"{method} ({path})"
