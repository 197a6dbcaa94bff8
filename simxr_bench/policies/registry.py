"""Every method by name (they read only the headset: :class:`~simxr_bench.policies.base.Policy`).

A method is one folder, ``simxr_bench/policies/<name>/``, holding its
configuration dataclass, its model and its policy, and a ``spec`` module that
registers its :class:`MethodSpec` (:func:`register`) where the method is defined.
:func:`methods` finds every folder's ``spec`` module and imports it on first use,
so adding a method edits no list; a method defined elsewhere (a test, a plug-in)
calls :func:`register` itself. :func:`load_policy` rebuilds a trained method from
its checkpoint. The teachers (privileged, they read the reference) have their own
registry, :mod:`simxr_bench.teachers.registry`.

A spec names its trainer and its evaluator as ``"module:attribute"`` strings (or
the objects themselves): methods import no trainer or evaluator, which sit floors
above them; the commands resolve the names (:func:`resolve`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from simxr_data.errors import InputError

from ..checkpoint import TrainingCheckpoint, checkpoint_file, load_checkpoint
from ..discovery import import_specs
from .base import Policy

# the entries of a student driven in simulation (DAgger from a teacher), the specs' defaults
STUDENT_TRAINER = "simxr_bench.train.student:train_student"
CLOSED_LOOP_EVALUATOR = "simxr_bench.eval.trained:evaluate_closed_loop"


@dataclass(frozen=True)
class MethodSpec:
    """What the generic ``train METHOD`` / ``eval METHOD`` commands and the trainers need
    to know of a method.

    ``name`` is its checkpoints' and run folders' method name (``kinpoly_v``) and
    ``command`` its command-line name (``kinpoly-v``; default: ``name`` with dashes).
    ``config`` is the model's configuration dataclass (``from_dict``/``to_dict``),
    ``build_model(config)`` makes the model and ``build_policy(model)`` the policy that
    acts on observations (None: the method is no controller, as UnrealEgo, which
    estimates a pose without simulation). ``trainer`` and ``evaluator`` are
    ``"module:attribute"`` names (or the objects) of the training and evaluation entries
    the commands call (:mod:`simxr_bench.commands.methods`; default: a simulated
    student's, :data:`STUDENT_TRAINER` and :data:`CLOSED_LOOP_EVALUATOR`); ``train_options`` and
    ``eval_options`` the dataclasses of the method's own command-line options beside
    the entry's shared ones (their fields' metadata: :func:`~.options.option`);
    ``train_help`` and ``eval_help`` the commands' help, examples included (``{entry}``
    in it: the entry's own paragraph, its ``help`` attribute). ``hooks``
    holds what the method adds to its trainer (for the DAgger trainer:
    ``network_config``, ``describe``; see the trainer's entry)."""

    name: str
    summary: str
    config: type
    build_model: Callable[[Any], Any]
    build_policy: Callable[[Any], Policy] | None
    trainer: str | Callable = STUDENT_TRAINER
    evaluator: str | Callable = CLOSED_LOOP_EVALUATOR
    train_options: type | None = None
    eval_options: type | None = None
    train_help: str = ""
    eval_help: str = ""
    command: str = ""
    hooks: dict[str, Any] = field(default_factory=dict)

    @property
    def cli_name(self) -> str:
        return self.command or self.name.replace("_", "-")

    def model_from_checkpoint(self, ckpt: TrainingCheckpoint):
        """The trained model of ``ckpt`` (its config and weights)."""
        model = self.build_model(self.config.from_dict(ckpt.config))
        model.load_state_dict(ckpt.model)
        return model


_METHODS: dict[str, MethodSpec] = {}
_discovered = False


def register(spec: MethodSpec) -> MethodSpec:
    """Add ``spec`` (a method of the same name is replaced); returns it."""
    _METHODS[spec.name] = spec
    return spec


def unregister(name: str) -> None:
    """Remove the method ``name`` (a test's own method, once the test is done)."""
    _METHODS.pop(name, None)


def methods() -> dict[str, MethodSpec]:
    """Every registered method by name, after importing once the ``spec`` module of every
    method folder under :mod:`simxr_bench.policies`."""
    global _discovered
    if not _discovered:
        _discovered = True
        import_specs(__package__)
    return dict(_METHODS)


def method(name: str) -> MethodSpec:
    """The registered method ``name`` (checkpoint name or command name); a ValueError
    naming the methods otherwise."""
    found = methods()
    for spec in found.values():
        if name in (spec.name, spec.cli_name):
            return spec
    raise ValueError(f"unknown method {name!r}; choose one of {sorted(found)}")


def method_of(config: Any) -> MethodSpec:
    """The registered method whose model ``config`` (an instance) configures."""
    for spec in methods().values():
        if type(config) is spec.config:
            return spec
    raise ValueError(f"no registered method is configured by a {type(config).__name__}")


def load_policy(path: str | Path, method_name: str | None = None):
    """(policy, checkpoint) of a trained method's checkpoint file or run folder."""
    ckpt = load_checkpoint(path, method_name)
    try:
        spec = method(ckpt.method)
        if spec.build_policy is None:
            raise ValueError(f"a {ckpt.method} model is no controller")
        return spec.build_policy(spec.model_from_checkpoint(ckpt)), ckpt
    except (RuntimeError, TypeError, ValueError) as exc:  # weights or config of another network
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(
            checkpoint_file(path),
            f"does not fit this toolkit's {ckpt.method} network (written by another version?): {first}",
        ) from None
