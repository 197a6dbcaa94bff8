"""Per-episode trajectories saved beside an evaluation file: ``<stem>.episodes.npz``.

The evaluation JSON (``<stem>.json``, :class:`~.method.MethodTable`) holds the
tables; its episodes' trajectories go into this sidecar, so the JSON stays
small. The JSON records the sidecar's file name and SHA-256
(``episodes_file: {"name", "sha256", "episodes"}``); a reader refuses a
sidecar whose digest differs (it belongs to another evaluation).

Content (numpy ``.npz``, no pickled objects; ``E`` episodes, episode ``i`` of ``n_i`` frames):

* ``format`` ``"simxr-episodes"``, ``version`` 1 (0-d arrays);
* ``names`` [E] str, ``frames`` [E] int64 (the sequence's length), ``fall_frame``
  [E] int64 (first frame SimXR's rule failed; -1: no fall), ``resets`` [E] int64;
* ``positions_<i>`` [n_i, 24, 3] float32: the simulated joints (physics methods) or the
  estimated ones (UnrealEgo), world frame, m (``<i>`` four digits);
* ``qpos_<i>`` [n_i, 76] float32: the simulated MuJoCo qpos (physics methods only;
  layout in :mod:`simxr_bench.sim.humanoid`).

Writing is deterministic (same episodes, same bytes) and atomic.
"""

from __future__ import annotations

import hashlib
import io
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simxr_data.atomic import atomic_write_bytes
from simxr_data.errors import InputError

from ..rollout.policy import PolicyEpisode

EPISODES_FORMAT = "simxr-episodes"
EPISODES_VERSION = 1
SUFFIX = ".episodes.npz"


@dataclass(frozen=True)
class SidecarRecord:
    """What the evaluation JSON says of its sidecar (key ``episodes_file``)."""

    name: str  # file name, in the JSON's folder
    sha256: str  # hex digest of the file's bytes
    episodes: int

    def to_dict(self) -> dict:
        return {"name": self.name, "sha256": self.sha256, "episodes": self.episodes}


def sidecar_path(eval_path: str | Path) -> Path:
    """``<stem>.episodes.npz`` beside ``<stem>.json``."""
    p = Path(eval_path)
    return p.with_name(p.stem + SUFFIX)


def encode_episodes(episodes: list[PolicyEpisode]) -> bytes:
    """The sidecar's bytes (module doc)."""
    arrays: dict[str, np.ndarray] = {
        "format": np.array(EPISODES_FORMAT),
        "version": np.array(EPISODES_VERSION, np.int64),
        "names": np.array([e.name for e in episodes], dtype=np.str_),
        "frames": np.array([e.frames for e in episodes], np.int64),
        "fall_frame": np.array([-1 if e.fall_frame is None else e.fall_frame for e in episodes], np.int64),
        "resets": np.array([e.resets for e in episodes], np.int64),
    }
    for i, e in enumerate(episodes):
        arrays[f"positions_{i:04d}"] = np.asarray(e.positions, np.float32)
        if e.qpos is not None:
            arrays[f"qpos_{i:04d}"] = np.asarray(e.qpos, np.float32)
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def write_episodes(eval_path: str | Path, episodes: list[PolicyEpisode]) -> SidecarRecord:
    """Write the sidecar of ``eval_path`` (atomically); returns the JSON's record of it."""
    data = encode_episodes(episodes)
    path = sidecar_path(eval_path)
    atomic_write_bytes(path, data)
    return SidecarRecord(path.name, hashlib.sha256(data).hexdigest(), len(episodes))


def read_episodes(eval_path: str | Path, record: dict) -> list[PolicyEpisode]:
    """The episodes of the sidecar that ``record`` (the JSON's ``episodes_file``) names,
    beside ``eval_path``. Raises :class:`InputError` (one line) for a missing, corrupt,
    other-format or mismatched (SHA-256) sidecar."""
    eval_path = Path(eval_path)
    name = str(record.get("name", ""))
    if not name or Path(name).name != name:
        raise InputError(eval_path, f"episodes_file names {name!r}, not a file name beside it")
    path = eval_path.with_name(name)
    try:
        data = path.read_bytes()
    except OSError:
        raise InputError(
            path,
            f"missing: {eval_path.name} names it as its trajectories sidecar; copy it beside "
            f"{eval_path.name} or evaluate again with --out",
        ) from None
    digest = hashlib.sha256(data).hexdigest()
    if digest != record.get("sha256"):
        raise InputError(
            path,
            f"does not belong to {eval_path.name} (sha256 {digest[:12]}..., the evaluation "
            f"recorded {str(record.get('sha256'))[:12]}...): evaluate again with --out",
        )
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            fmt, version = str(z["format"]), int(z["version"])
            if fmt != EPISODES_FORMAT or version != EPISODES_VERSION:
                raise InputError(
                    path, f"{fmt} version {version}; this toolkit reads {EPISODES_FORMAT} version {EPISODES_VERSION}"
                )
            out = []
            for i, n in enumerate(z["names"].tolist()):
                fall = int(z["fall_frame"][i])
                qkey = f"qpos_{i:04d}"
                out.append(
                    PolicyEpisode(
                        str(n),
                        int(z["frames"][i]),
                        z[f"positions_{i:04d}"].astype(np.float64),
                        None if fall < 0 else fall,
                        int(z["resets"][i]),
                        z[qkey].astype(np.float64) if qkey in z.files else None,
                    )
                )
    except (KeyError, ValueError, OSError, zipfile.BadZipFile) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(path, f"cannot read the trajectories sidecar: {exc}") from None
    return out
