"""What every evaluation entry shares: the options of every ``eval METHOD`` command and
the outcome it hands back.

A method's spec names its evaluation entry, a function ``entry(spec, shared, own, given)
-> Evaluation`` with an ``options`` attribute (a subclass of :class:`EvalOptions`), as
its training entry (:mod:`simxr_bench.train.run`). The command prints the outcome's
text and, with ``--out``, saves its result.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from simxr_data.errors import InputError

from ..checkpoint import TrainingCheckpoint
from ..policies.options import option


@dataclass(frozen=True)
class EvalOptions:
    """The options of every ``eval METHOD`` command (``{command}``: the method's)."""

    checkpoint: Path = option(kind="path", required=True)  # noqa: RUF009
    """Run folder (or its checkpoint.pt) of simxr-bench train {command}."""
    dataset: Path | None = option(None, kind="path")  # noqa: RUF009
    """Dataset to evaluate on: a render (simxr-data render) or ADT shards (simxr-data adt-shards). Give this or
    --headset-trajectory.
    """
    headset_trajectory: Path | None = option(None, kind="path")  # noqa: RUF009
    """Instead of a dataset: a real headset's trajectory (an Aria MPS closed_loop_trajectory.csv or its folder), no
    images, no body ground truth: Succ, head acc and vel against it, and a video of the avatar.
    """
    split: str = option("test", kind="choice", choices=("test", "train", "all"))
    """Sequences to evaluate."""
    feasible_only: bool = option(kind="flag")
    """Evaluate the sequences a humanoid can follow on a flat floor only (the table shows feasible rows either
    way).
    """
    threads: int = option(1, kind="int", low=1)
    """Torch threads."""
    device: str = option("cpu")
    """Torch device of the network (cuda on a GPU)."""
    out: Path | None = option(None, kind="file")  # noqa: RUF009
    """Write the result as JSON: the table (simxr-eval format, what simxr-bench report reads), or with
    --headset-trajectory the simxr-headset-eval format.
    """
    quiet: bool = option(kind="flag")
    """No progress bar."""


@dataclass(frozen=True)
class Evaluation:
    """What an evaluation entry returns: the ``text`` to print and the ``result``
    (``result.save(path)`` writes it)."""

    text: str
    result: Any

    def save(self, path: str | Path) -> None:
        self.result.save(path)


def require_same_rig(ckpt: TrainingCheckpoint, rig_name: str, dataset: str | Path, where: str | Path) -> None:
    """An :class:`~simxr_data.errors.InputError` (naming the checkpoint ``where``) unless
    ``ckpt`` was trained on the rig ``rig_name`` of ``dataset``."""
    if ckpt.rig != rig_name:
        raise InputError(
            where,
            f"was trained on the {ckpt.rig!r} rig; {dataset} is {rig_name!r}: evaluate on a dataset of the same rig",
        )
