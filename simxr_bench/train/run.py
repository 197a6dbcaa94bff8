"""What every training entry shares: the options every trainer takes and the job it hands
back to the command.

A method's spec (:class:`~simxr_bench.policies.registry.MethodSpec`) names its training
entry, a function ``entry(spec, shared, own, given) -> TrainJob`` with an ``options``
attribute (the dataclass of its shared options, a subclass of :class:`RunOptions`);
``own`` is an instance of the spec's ``train_options`` (or None) and ``given`` the names
of the options given on the command line (not left at their defaults). The command
(:mod:`simxr_bench.commands.methods`) builds the options from those dataclasses, calls
the entry, and runs the job under a progress bar. Every trainer saves its run folder the
same way (:func:`save_run`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from simxr_data.atomic import atomic_write_bytes

from ..checkpoint import TrainingCheckpoint, save_checkpoint
from ..policies.options import option


@dataclass(frozen=True)
class RunOptions:
    """The options of every ``train METHOD`` command."""

    dataset: Path = option(kind="path", required=True)  # noqa: RUF009
    """Rendered dataset (simxr-data render); its train split is used."""
    out: Path = option(kind="dir", required=True)  # noqa: RUF009
    """Run folder: checkpoint.pt, config.json, log.jsonl, curve.png. Re-run the same command to resume."""
    feasible_only: bool = option(kind="flag")
    """Train on the sequences a humanoid can follow on a flat floor only (simxr-data info --check names the others:
    climbing, sitting on things, uneven ground).
    """
    threads: int = option(1, kind="int", low=1)
    """Torch threads for the network."""
    device: str = option("cpu")
    """Torch device of the network (cuda on a GPU)."""
    max_minutes: float | None = option(None, kind="float", low=0.0, low_open=True)
    """Stop (with a checkpoint) once this much wall time has passed; re-run to go on."""
    seed: int = option(0, kind="int", low=0)
    """Seed of every random draw."""
    quiet: bool = option(kind="flag")
    """No progress bar."""


@dataclass
class TrainJob:
    """A prepared run for the command to drive: ``banner`` printed first, then
    ``trainer.train(progress, max_seconds)`` under a bar of ``total`` ``unit``s starting
    at ``initial``, its postfix ``postfix(log)`` after each progress call, and
    ``summary(checkpoint)`` printed at the end."""

    banner: str
    trainer: Any
    desc: str
    unit: str
    total: int
    initial: int
    postfix: Callable[[dict], dict[str, str]]
    summary: Callable[[Any], str]

    def run(self, progress: Callable[[dict], None], max_minutes: float | None) -> str:
        """Train (``progress`` called with each log entry); the summary line."""
        ckpt = self.trainer.train(progress, None if max_minutes is None else 60.0 * max_minutes)
        return self.summary(ckpt)


def save_run(run_dir: str | Path, ckpt: TrainingCheckpoint, history: list[dict]) -> None:
    """A run folder's checkpoint (``checkpoint.pt``, :func:`~simxr_bench.checkpoint.save_checkpoint`)
    and its log (``log.jsonl``, one entry a line, a value that is no finite number as null),
    both written atomically; the trainer draws its own ``curve.png``."""
    save_checkpoint(run_dir, ckpt)
    lines = "".join(json.dumps(finite(h)) + "\n" for h in history)
    atomic_write_bytes(Path(run_dir) / "log.jsonl", lines.encode())


def write_run_config(run_dir: str | Path, config: dict) -> None:
    """A run folder's ``config.json`` (what the run was asked to do), written atomically."""
    atomic_write_bytes(Path(run_dir) / "config.json", json.dumps(config, indent=1).encode())


def finite(entry: dict) -> dict:
    """A log entry with NaN and infinities as None (JSON has neither)."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in entry.items()}
