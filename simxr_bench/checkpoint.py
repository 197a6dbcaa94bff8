"""One checkpoint format for everything trained (``simxr-checkpoint``, version 1).

A checkpoint is one ``torch.save`` file (``RUN/checkpoint.pt``), written to a
temporary name and renamed (:func:`simxr_data.atomic.atomic_path`), so a run
killed at any moment leaves the previous checkpoint whole. It holds:

``format``, ``version``; ``method`` (registry name); ``config`` (the method's
configuration, a dict); ``train_config`` (the trainer's); ``model`` (state
dict: weights and the running normalisers, which are buffers);
``optimizer`` (state dict); ``rng`` (torch's CPU generator state);
``sampler`` (the sequence sampler's state: hard-negative counts); ``replay``
(the trainer's aggregated samples, where it keeps any); ``extra`` (modules
trained beside the model, such as an RL critic);
``dataset`` (identity of the training data: folder, rig, cameras, config hash,
counts); ``rig``; ``epoch``, ``samples``; ``history`` (one dict per logged
epoch or evaluation).

Loading checks the format and version and names the file and the problem in
one line (:class:`~simxr_data.errors.InputError`) for anything else.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from simxr_data.atomic import atomic_path
from simxr_data.errors import InputError

FORMAT = "simxr-checkpoint"
VERSION = 1
FILE_NAME = "checkpoint.pt"


@dataclass
class TrainingCheckpoint:
    """The contents of a checkpoint file (module doc)."""

    method: str
    config: dict
    model: dict
    train_config: dict = field(default_factory=dict)
    optimizer: dict | None = None
    rng: Any = None
    sampler: dict = field(default_factory=dict)
    replay: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    dataset: dict = field(default_factory=dict)
    rig: str = ""
    epoch: int = 0
    samples: int = 0
    history: list[dict] = field(default_factory=list)


def checkpoint_file(path: str | Path) -> Path:
    """``path`` itself, or ``path/checkpoint.pt`` for a run folder."""
    path = Path(path)
    return path / FILE_NAME if path.is_dir() or path.suffix == "" else path


def save_checkpoint(path: str | Path, ckpt: TrainingCheckpoint) -> Path:
    """Write ``ckpt`` atomically to ``path`` (a file, or a run folder)."""
    target = checkpoint_file(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": FORMAT, "version": VERSION, **ckpt.__dict__}
    with atomic_path(target) as tmp:
        torch.save(payload, tmp)
    return target


def load_checkpoint(path: str | Path, method: str | None = None) -> TrainingCheckpoint:
    """Read a checkpoint (a file or a run folder); ``method``: the one it must hold."""
    target = checkpoint_file(path)
    if not target.exists():
        raise InputError(target, "checkpoint not found (train one first, or check the path)")
    try:
        data = torch.load(target, map_location="cpu", weights_only=False)
    except Exception as exc:  # noqa: BLE001 - torch.load raises many types for a bad file
        raise InputError(target, f"not a readable checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(target, f"not a {FORMAT} file")
    if int(data.get("version", 0)) > VERSION:
        raise InputError(target, f"checkpoint version {data['version']} is newer than this toolkit's {VERSION}")
    if method is not None and data.get("method") != method:
        raise InputError(target, f"holds a {data.get('method')!r} model, not {method!r}")
    known = TrainingCheckpoint.__dataclass_fields__
    try:
        return TrainingCheckpoint(**{k: v for k, v in data.items() if k in known})
    except TypeError as exc:
        raise InputError(target, f"incomplete checkpoint: {exc}") from None
