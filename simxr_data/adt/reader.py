"""Read an Aria Digital Twin (ADT) sequence folder into the world convention.

ADT's scene frame is Y up (gravity (0, -9.81, 0)), metres, device time in ns.
Ours is Z up; points map with the same proper rotation as BVH,
(x, y, z)_world = (z, x, y)_adt, so the scene's up axis becomes +z and the
floor (scene y = 0) stays at z = 0.

Files used: ``Skeleton_<name>.json`` (51 joints per frame, ~120 Hz),
``skeleton_aria_association.json`` (which skeleton wears which device),
``aria_trajectory.csv`` (T_scene_device per frame), ``metadata.json`` (device
serial). Images and calibration come from ``video.vrs`` (see ``adt.shards``).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..errors import InputError

ADT_JOINT_NAMES: tuple[str, ...] = tuple(
    "Skeleton Ab Chest Neck Head LShoulder LUArm LFArm LHand "  # noqa: SIM905 - the names as ADT lists them
    "LThumb1 LThumb2 LThumb3 LIndex1 LIndex2 LIndex3 LMiddle1 LMiddle2 LMiddle3 "
    "LRing1 LRing2 LRing3 LPinky1 LPinky2 LPinky3 RShoulder RUArm RFArm RHand "
    "RThumb1 RThumb2 RThumb3 RIndex1 RIndex2 RIndex3 RMiddle1 RMiddle2 RMiddle3 "
    "RRing1 RRing2 RRing3 RPinky1 RPinky2 RPinky3 LThigh LShin LFoot LToe RThigh RShin RFoot RToe".split()
)
ADT_TO_WORLD = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: an Aria MPS trajectory CSV's (ADT's aria_trajectory.csv, MPS's closed_loop_trajectory.csv) device
#: pose in the world (m; quaternion x, y, z, w) and gravity in the world (m/s^2)
POSE_COLUMNS = tuple(f"{c}_world_device" for c in ("tx", "ty", "tz", "qx", "qy", "qz", "qw"))
GRAVITY_COLUMNS = ("gravity_x_world", "gravity_y_world", "gravity_z_world")
_TRAJECTORY_COLUMNS = ("tracking_timestamp_us", *POSE_COLUMNS)


@dataclass(frozen=True)
class AdtSequence:
    """One ADT sequence in the world convention (Z up, metres, ns device time)."""

    folder: Path
    name: str
    serial: str  # device serial
    skeleton_name: str
    skeleton_t_ns: np.ndarray  # [N] int64
    joints: np.ndarray  # [N, 51, 3] world, NaN where tracking was lost
    device_t_ns: np.ndarray  # [M] int64
    T_world_device: np.ndarray  # [M, 4, 4]

    def overlap_ns(self) -> tuple[int, int]:
        return max(self.skeleton_t_ns[0], self.device_t_ns[0]), min(self.skeleton_t_ns[-1], self.device_t_ns[-1])


def is_adt_sequence(folder: Path) -> bool:
    return (folder / "aria_trajectory.csv").is_file() or any(folder.glob("Skeleton_*.json"))


def find_sequences(path: str | Path) -> list[Path]:
    """``path`` itself if it is an ADT sequence folder, else its sequence subfolders."""
    path = Path(path)
    if not path.is_dir():
        raise InputError(path, "not a folder (give an ADT sequence folder or a folder of them)")
    if is_adt_sequence(path):
        return [path]
    found = sorted(p for p in path.iterdir() if p.is_dir() and is_adt_sequence(p))
    if not found:
        raise InputError(path, "not an ADT sequence (no aria_trajectory.csv or Skeleton_*.json) and holds none")
    return found


def read_sequence(folder: str | Path) -> AdtSequence:
    folder = Path(folder)
    for required in ("metadata.json", "aria_trajectory.csv", "skeleton_aria_association.json"):
        if not (folder / required).is_file():
            raise InputError(folder, f"not a complete ADT sequence: {required} is missing")
    serial = str(_read_json(folder / "metadata.json").get("serial", ""))
    skeleton_file = _associated_skeleton(folder, serial)
    t_skel, joints = _read_skeleton(skeleton_file)
    t_dev, T = _read_trajectory(folder / "aria_trajectory.csv")
    seq = AdtSequence(
        folder, folder.name, serial, skeleton_file.stem.removeprefix("Skeleton_"), t_skel, joints, t_dev, T
    )
    start, stop = seq.overlap_ns()
    if stop <= start:
        raise InputError(folder, "skeleton timestamps do not overlap the device trajectory")
    return seq


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(path, f"cannot read JSON: {exc}") from None


def _associated_skeleton(folder: Path, serial: str) -> Path:
    meta = _read_json(folder / "skeleton_aria_association.json").get("SkeletonMetadata", [])
    mine = [m for m in meta if str(m.get("AssociatedDeviceSerial")) == serial]
    if not mine:
        others = ", ".join(f"{m.get('SkeletonName')} -> {m.get('AssociatedDeviceSerial')}" for m in meta) or "none"
        raise InputError(
            folder, f"no skeleton is associated with this sequence's device {serial} (associations: {others})"
        )
    path = folder / f"{mine[0]['SkeletonName']}.json"
    if not path.is_file():
        raise InputError(path, "the skeleton associated with the device is missing")
    return path


def _read_skeleton(path: Path) -> tuple[np.ndarray, np.ndarray]:
    frames = _read_json(path).get("frames")
    if not frames:
        raise InputError(path, "skeleton file has no frames")
    try:
        t = np.array([int(f["timestamp_ns"]) for f in frames], dtype=np.int64)
        joints = np.array([f["joints"] for f in frames], dtype=np.float64)
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(path, f"malformed skeleton frames ({exc})") from None
    if joints.ndim != 3 or joints.shape[1:] != (len(ADT_JOINT_NAMES), 3):
        raise InputError(path, f"expected 51 joints x 3 per frame, got shape {joints.shape[1:]}")
    if np.any(np.diff(t) <= 0):
        raise InputError(path, "skeleton timestamps are not increasing")
    return t, joints @ ADT_TO_WORLD.T


def _read_trajectory(path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        missing = [c for c in _TRAJECTORY_COLUMNS if rows and c not in rows[0]]
        if not rows or missing:
            raise InputError(path, f"trajectory has no rows or lacks columns {', '.join(missing)}")
        values = np.array([[float(r[c]) for c in _TRAJECTORY_COLUMNS] for r in rows])
    except (OSError, ValueError, csv.Error) as exc:
        raise InputError(path, f"cannot read trajectory: {exc}") from None
    if not np.isfinite(values).all():
        raise InputError(path, "trajectory contains NaN values")
    t_ns = values[:, 0].astype(np.int64) * 1000
    T = np.tile(np.eye(4), (len(values), 1, 1))
    T[:, :3, :3] = ADT_TO_WORLD @ Rotation.from_quat(values[:, 4:8]).as_matrix()
    T[:, :3, 3] = values[:, 1:4] @ ADT_TO_WORLD.T
    return t_ns, T


def device_poses_at(seq: AdtSequence, t_ns: np.ndarray, hold_ns: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``T_world_device`` [T, 4, 4] at times ``t_ns`` [T] and whether each is known [T].

    Translation interpolated linearly, rotation by slerp; up to ``hold_ns``
    outside the trajectory the end pose is held; further out unknown (identity).
    """
    ts, T = seq.device_t_ns, seq.T_world_device
    t = np.asarray(t_ns, dtype=np.int64)
    known = (t >= ts[0] - hold_ns) & (t <= ts[-1] + hold_ns)
    tc = np.clip(t, ts[0], ts[-1]).astype(np.float64)
    out = np.tile(np.eye(4), (len(t), 1, 1))
    if len(ts) == 1:
        out[:] = T[0]
    else:
        tf = ts.astype(np.float64)
        out[:, :3, :3] = Slerp(tf, Rotation.from_matrix(T[:, :3, :3]))(tc).as_matrix()
        for k in range(3):
            out[:, k, 3] = np.interp(tc, tf, T[:, k, 3])
    out[~known] = np.eye(4)
    return out, known
