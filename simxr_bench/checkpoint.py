"""One checkpoint format for everything trained (``simxr-checkpoint``, version 1).

A checkpoint is one ``torch.save`` file (``RUN/checkpoint.pt``), written to a
temporary name and renamed (:func:`simxr_data.atomic.atomic_path`), so a run
killed at any moment leaves the previous checkpoint whole; the same contents
give the same bytes. It holds:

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

Nothing a checkpoint holds can run code when it is loaded: the file holds only
tensors, numbers, strings, booleans, None, lists, tuples and dicts (configurations
as plain dicts, rebuilt into their dataclasses by the code that reads them; numpy
arrays are stored as tensors, numpy numbers as Python numbers; :func:`plain`), and
it is read with ``torch.load(weights_only=True)``, PyTorch's restricted unpickler.
A file that needs anything else (a checkpoint written before this rule, or a
crafted one) is refused in one line that names the classes it would have to
import; :func:`upgrade_checkpoint` (``simxr-bench checkpoint upgrade OLD NEW``)
converts an older file that the user trusts.

Loading checks the format and version and names the file and the problem in
one line (:class:`~simxr_data.errors.InputError`) for anything else.
"""

from __future__ import annotations

import dataclasses
import pickle
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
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

    @property
    def train_seconds(self) -> float:
        """Wall time the run has trained so far: the sum of its log entries' ``seconds``."""
        return float(sum(h.get("seconds") or 0.0 for h in self.history))


def checkpoint_file(path: str | Path) -> Path:
    """``path`` itself, or ``path/checkpoint.pt`` for a run folder."""
    path = Path(path)
    return path / FILE_NAME if path.is_dir() or path.suffix == "" else path


def plain(value: Any, where: str = "checkpoint", dataclasses_too: bool = False) -> Any:
    """``value`` as what the safe loader reads back: tensors, None, bool, int, float, str,
    and lists, tuples and dicts of them. numpy arrays become tensors
    (same dtype and values), numpy numbers Python numbers, paths strings; with
    ``dataclasses_too`` (:func:`upgrade_checkpoint`), dataclass objects become dicts.
    Anything else is a TypeError naming where it sits (``where``): a programming error,
    caught by the first save of a run."""
    if isinstance(value, np.generic):  # before float: numpy's float64 is a float too
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str, torch.Tensor)):
        return value
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise TypeError(f"{where}: a numpy array of Python objects cannot be stored")
        return torch.from_numpy(np.ascontiguousarray(value))
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, dict):
        out = OrderedDict() if isinstance(value, OrderedDict) else {}  # a state dict stays one
        for k, v in value.items():
            out[plain(k, f"{where} key {k!r}", dataclasses_too)] = plain(v, f"{where}[{k!r}]", dataclasses_too)
        if hasattr(value, "_metadata"):  # a module state dict's versions (read by load_state_dict)
            out._metadata = plain(value._metadata, f"{where}._metadata", dataclasses_too)
        return out
    if isinstance(value, (list, tuple)):
        items = [plain(v, f"{where}[{i}]", dataclasses_too) for i, v in enumerate(value)]
        return items if isinstance(value, list) else tuple(items)
    if dataclasses_too and dataclasses.is_dataclass(value) and not isinstance(value, type):
        return plain(dataclasses.asdict(value), where, dataclasses_too)
    raise TypeError(f"{where}: a {type(value).__module__}.{type(value).__qualname__} cannot be stored in a checkpoint")


def save_checkpoint(path: str | Path, ckpt: TrainingCheckpoint) -> Path:
    """Write ``ckpt`` atomically to ``path`` (a file, or a run folder), in the safe form (:func:`plain`)."""
    target = checkpoint_file(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    payload = plain({"format": FORMAT, "version": VERSION, **ckpt.__dict__})
    with atomic_path(target) as tmp, open(tmp, "wb") as f:
        torch.save(payload, f)  # a file object: the archive is named "archive", not after the temporary name
    return target


def _unsafe_globals(target: Path) -> list[str]:
    """The Python globals a pickle in ``target`` would import (read without running any)."""
    try:
        return torch.serialization.get_unsafe_globals_in_checkpoint(target)
    except Exception:  # noqa: BLE001 - only used to word the error
        return []


def _read_safely(target: Path) -> Any:
    """``torch.load(weights_only=True)``, each failure as one line."""
    try:
        return torch.load(target, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        names = _unsafe_globals(target)
        if not names:  # not a pickle of objects: damaged, or not a checkpoint at all
            raise InputError(target, f"not a readable checkpoint (UnpicklingError: {_unpickler_says(exc)})") from None
        what = ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")
        raise InputError(
            target,
            f"refused: loading it needs Python objects ({what}) that the safe loader does not allow, as "
            f"they could run code; this toolkit's checkpoints hold only tensors and plain values. If you "
            f"trust this file (an older checkpoint of your own), convert it once: "
            f"simxr-bench checkpoint upgrade {target} NEW.pt",
        ) from None
    except Exception as exc:  # noqa: BLE001 - torch.load raises many types for a bad file
        raise InputError(target, f"not a readable checkpoint ({type(exc).__name__}: {_first_line(exc)})") from None


def _unpickler_says(exc: BaseException) -> str:
    """What torch's restricted unpickler found ("Unsupported operand 110"), without its advice
    to load the file unsafely."""
    text = str(exc)
    if "WeightsUnpickler error:" in text:
        text = text.split("WeightsUnpickler error:", 1)[1]
        text = text.split("Check the documentation of torch.load", 1)[0]
    return " ".join(text.split()) or type(exc).__name__


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def load_checkpoint(path: str | Path, method: str | None = None) -> TrainingCheckpoint:
    """Read a checkpoint (a file or a run folder); ``method``: the one it must hold."""
    target = checkpoint_file(path)
    if not target.exists():
        raise InputError(target, "checkpoint not found (train one first, or check the path)")
    data = _read_safely(target)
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


def upgrade_checkpoint(old: str | Path, new: str | Path) -> Path:
    """Rewrite the trusted checkpoint ``old`` in the safe form at ``new`` (a file or a run folder).

    ``old`` is read with torch's **unrestricted** loader, which runs whatever code the
    file holds: only for a file the user trusts (``simxr-bench checkpoint upgrade``
    says so). Its contents are converted by :func:`plain` (dataclasses to dicts, numpy
    arrays to tensors) and written with :func:`save_checkpoint`; the result is read
    back with the safe loader before this returns.
    """
    source, target = checkpoint_file(old), checkpoint_file(new)
    if not source.exists():
        raise InputError(source, "checkpoint not found")
    if source.resolve() == target.resolve():
        raise InputError(target, "give another file to write than the one read")
    try:
        data = torch.load(source, map_location="cpu", weights_only=False)  # trusted by the user, see above
    except Exception as exc:  # noqa: BLE001 - torch.load raises many types for a bad file
        raise InputError(source, f"not a readable checkpoint ({type(exc).__name__}: {_first_line(exc)})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(source, f"not a {FORMAT} file")
    if int(data.get("version", 0)) > VERSION:
        raise InputError(source, f"checkpoint version {data['version']} is newer than this toolkit's {VERSION}")
    known = TrainingCheckpoint.__dataclass_fields__
    try:
        fields = {k: plain(v, k, dataclasses_too=True) for k, v in data.items() if k in known}
        ckpt = TrainingCheckpoint(**fields)
    except TypeError as exc:
        raise InputError(source, f"cannot be converted: {exc}") from None
    save_checkpoint(target, ckpt)
    load_checkpoint(target, ckpt.method)
    return target
