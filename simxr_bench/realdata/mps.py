"""An Aria MPS closed-loop trajectory as the headset poses of a rig, at 30 fps.

**Input**: the ``closed_loop_trajectory.csv`` of Project Aria's Machine Perception
Services (MPS), or a folder holding it (directly, or in ``trajectory/`` or
``slam/``). The columns read: ``graph_uid``, ``tracking_timestamp_us``,
``tx/ty/tz_world_device``, ``qx/qy/qz/qw_world_device`` and
``gravity_x/y/z_world`` (the other columns are ignored). It is read by
projectaria_tools' own loader (``projectaria_tools.core.mps.read_closed_loop_trajectory``,
reader ``"projectaria_tools"``) where that package is installed, else by a small
parser of the same columns (reader ``"csv"``); both give the same samples. A file
that cannot be read, a missing column, a malformed row, NaN or infinite values,
times that do not increase, or poses of more than one graph (one world frame each)
raise :class:`~simxr_data.errors.InputError` with one line.

**Frames** (the one convention of this module):

* *device*: MPS's device frame is the frame of Aria's ``camera-slam-left`` (the
  origin of Aria's calibration, where that camera's T_Device_Camera is identity);
* *headset*: the rig's headset frame (Aria CPF axes: x left, y up, z forward). The
  wearer's head is what the trajectory measures, and the rig's headset is worn on
  it::

      T_world_headset = A @ T_world_device @ T_device_cpf @ T_head_cpf^-1 @ T_head_headset

  with ``T_device_cpf = T_cpf_slamleft^-1`` (the aria rig's ``camera-slam-left``
  ``T_headset_camera``: projectaria's CAD CPF), ``T_head_cpf`` the aria rig's
  mount and ``T_head_headset`` the target rig's mount (for the aria rig the last
  two cancel and the headset is the CPF);
* *world*: MPS worlds are gravity-aligned with gravity along -z
  (``gravity_world = (0, 0, -9.81)``); in general ``A`` is the smallest rotation
  taking the mean gravity direction onto -z, so the output world is z up. Its
  origin stays MPS's (near the first device pose): the height is set later by the
  real-data protocol (:mod:`.protocol`).

**Resampling**: frames at ``fps`` (30, the control rate) from the first sample,
``t_k = t_0 + k / fps`` up to the last sample; positions interpolated linearly,
rotations by slerp between the neighbouring samples (MPS gives about 1 kHz).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from simxr_data.adt.reader import GRAVITY_COLUMNS, POSE_COLUMNS
from simxr_data.errors import InputError
from simxr_data.rig import Rig, load_rig

FILE_NAME = "closed_loop_trajectory.csv"
SUBFOLDERS = ("", "trajectory", "slam")
DEVICE_CAMERA = "camera-slam-left"  # the camera whose frame is Aria's device frame
COLUMNS = ("graph_uid", "tracking_timestamp_us", *POSE_COLUMNS, *GRAVITY_COLUMNS)
READERS = ("auto", "projectaria_tools", "csv")


@dataclass(frozen=True, eq=False)
class MpsSamples:
    """The rows of a closed-loop trajectory (N samples, MPS's world and device frames, m)."""

    path: Path
    reader: str  # "projectaria_tools" | "csv"
    t_us: np.ndarray  # [N] int64 tracking timestamps (µs)
    T_world_device: np.ndarray  # [N, 4, 4]
    gravity_world: np.ndarray  # [N, 3] m/s^2
    graph_uid: str

    def __len__(self) -> int:
        return int(self.t_us.shape[0])


@dataclass(frozen=True, eq=False)
class HeadsetTrajectory:
    """A headset trajectory at ``fps`` (module doc: frames, z-up world, m)."""

    path: Path
    reader: str
    rig: str  # the rig whose headset frame the poses are in
    fps: float
    t_s: np.ndarray  # [T] s since the first sample
    T_world_headset: np.ndarray  # [T, 4, 4]
    samples: int  # rows of the file
    gravity_world: np.ndarray  # [3] mean gravity of the file (MPS world, m/s^2)

    @property
    def num_frames(self) -> int:
        return int(self.T_world_headset.shape[0])

    @property
    def duration_s(self) -> float:
        """Time the frames span (s)."""
        return float(self.t_s[-1] - self.t_s[0]) if self.num_frames else 0.0

    def trimmed(self, frames: int) -> HeadsetTrajectory:
        """The first ``frames`` frames."""
        return HeadsetTrajectory(
            self.path,
            self.reader,
            self.rig,
            self.fps,
            self.t_s[:frames],
            self.T_world_headset[:frames],
            self.samples,
            self.gravity_world,
        )


# ------------------------------------------------------------------ reading
def find_trajectory_file(path: str | Path) -> Path:
    """``path`` itself, or the closed-loop trajectory inside the folder ``path``."""
    path = Path(path)
    if path.is_dir():
        for sub in SUBFOLDERS:
            candidate = path / sub / FILE_NAME
            if candidate.is_file():
                return candidate
        raise InputError(path, f"no {FILE_NAME} in this folder (nor in its trajectory/ or slam/)")
    if not path.exists():
        raise InputError(path, "not found")
    return path


def read_closed_loop_trajectory(path: str | Path, reader: str = "auto") -> MpsSamples:
    """The samples of an MPS closed-loop trajectory (module doc): ``reader`` "auto"
    (projectaria_tools where installed, else "csv"), "projectaria_tools" or "csv"."""
    if reader not in READERS:
        raise ValueError(f"unknown reader {reader!r}; choose one of {READERS}")
    path = find_trajectory_file(path)
    if reader == "auto":
        reader = "projectaria_tools" if _has_projectaria() else "csv"
    samples = _read_projectaria(path) if reader == "projectaria_tools" else _read_csv(path)
    _check(samples)
    return samples


def _has_projectaria() -> bool:
    try:
        from projectaria_tools.core import mps  # noqa: F401
    except ImportError:
        return False
    return True


def _read_projectaria(path: Path) -> MpsSamples:
    """projectaria_tools' loader; it skips what it cannot parse (and says so on its log),
    so a short read is re-parsed here for the line that is wrong."""
    from projectaria_tools.core import mps

    poses = mps.read_closed_loop_trajectory(str(path))
    rows = _data_rows(path)
    if len(poses) != rows:
        _check(_read_csv(path))  # raises the problem of the first bad line
        raise InputError(path, f"projectaria_tools read {len(poses)} of its {rows} rows (its message above says why)")
    one_us = timedelta(microseconds=1)
    t_us = np.array([p.tracking_timestamp // one_us for p in poses], dtype=np.int64)
    T = np.stack([np.asarray(p.transform_world_device.to_matrix(), np.float64) for p in poses])
    gravity = np.stack([np.asarray(p.gravity_world, np.float64) for p in poses])
    uids = {str(p.graph_uid) for p in poses}
    return MpsSamples(path, "projectaria_tools", t_us, T, gravity, _one_graph(path, uids))


def _data_rows(path: Path) -> int:
    try:
        with open(path, encoding="utf-8") as f:
            return max(sum(1 for line in f if line.strip()) - 1, 0)
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(path, f"cannot read: {err}") from None


def _read_csv(path: Path) -> MpsSamples:
    """The columns of :data:`COLUMNS`, parsed row by row (module doc)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise InputError(path, f"cannot read as CSV: {err}") from None
    if not rows:
        raise InputError(path, "empty file: not an MPS closed-loop trajectory")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise InputError(path, f"not an MPS closed-loop trajectory: no column {missing[0]!r} in the header")
    index = [header.index(c) for c in COLUMNS]
    t_us, values, uids = [], [], set()
    for n, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise InputError(path, f"line {n}: {len(row)} fields, the header has {len(header)}")
        uids.add(row[index[0]].strip())
        try:
            t_us.append(int(row[index[1]]))
        except ValueError:
            raise InputError(path, f"line {n}: tracking_timestamp_us {row[index[1]]!r} is not an integer") from None
        line = []
        for c, k in zip(COLUMNS[2:], index[2:]):
            try:
                line.append(float(row[k]))
            except ValueError:
                raise InputError(path, f"line {n}: {c} {row[k]!r} is not a number") from None
        values.append(line)
    if not values:
        raise InputError(path, "holds a header but no poses")
    v = np.asarray(values, dtype=np.float64)
    T = np.tile(np.eye(4), (len(v), 1, 1))
    T[:, :3, 3] = v[:, :3]
    q = v[:, 3:7]
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    good = np.isfinite(q).all(axis=1) & (norm[:, 0] > 1e-9)
    if good.all():
        T[:, :3, :3] = Rotation.from_quat(q / norm).as_matrix()
    else:
        T[:, :3, :3] = np.nan
        ok = np.flatnonzero(good)
        if ok.size:
            T[ok, :3, :3] = Rotation.from_quat(q[ok] / norm[ok]).as_matrix()
    return MpsSamples(path, "csv", np.asarray(t_us, np.int64), T, v[:, 7:10], _one_graph(path, uids))


def _one_graph(path: Path, uids: set[str]) -> str:
    if len(uids) > 1:
        raise InputError(
            path,
            f"holds poses of {len(uids)} graphs (graph_uid), each in its own world frame; "
            "split the file by graph_uid and give one",
        )
    return next(iter(uids), "")


def _check(s: MpsSamples) -> None:
    bad = ~(np.isfinite(s.T_world_device).all(axis=(1, 2)) & np.isfinite(s.gravity_world).all(axis=1))
    if bad.any():
        raise InputError(
            s.path,
            f"line {int(np.argmax(bad)) + 2}: NaN or infinite values (pose or gravity); {int(bad.sum())} row(s) in all",
        )
    if len(s) < 2:
        raise InputError(s.path, f"holds {len(s)} pose(s); a trajectory needs at least two")
    step = np.diff(s.t_us)
    if (step <= 0).any():
        k = int(np.argmax(step <= 0))
        raise InputError(
            s.path,
            f"line {k + 3}: tracking_timestamp_us {int(s.t_us[k + 1])} is not after the "
            f"previous row's {int(s.t_us[k])}",
        )
    g = np.linalg.norm(s.gravity_world, axis=1)
    if (g < 1e-6).any():
        raise InputError(s.path, f"line {int(np.argmax(g < 1e-6)) + 2}: zero gravity vector")


# ------------------------------------------------------------------ frames and rate
def gravity_alignment(gravity_world: np.ndarray) -> np.ndarray:
    """[3, 3] the smallest rotation taking the mean direction of ``gravity_world`` [N, 3]
    (or [3]) onto -z."""
    g = np.asarray(gravity_world, dtype=np.float64).reshape(-1, 3).mean(axis=0)
    g = g / np.linalg.norm(g)
    down = np.array([0.0, 0.0, -1.0])
    axis = np.cross(g, down)
    s, c = np.linalg.norm(axis), float(g @ down)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])  # already down, or upside down: turn about x
    return Rotation.from_rotvec(axis / s * np.arctan2(s, c)).as_matrix()


def resample(t_s: np.ndarray, poses: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Poses [N, 4, 4] at times ``t_s`` [N] (increasing, s) resampled at ``fps`` from
    ``t_s[0]`` (module doc); returns (times [T], poses [T, 4, 4])."""
    t_s = np.asarray(t_s, dtype=np.float64)
    count = int(np.floor((t_s[-1] - t_s[0]) * fps + 1e-9)) + 1
    t = t_s[0] + np.arange(count) / fps
    out = np.tile(np.eye(4), (count, 1, 1))
    for k in range(3):
        out[:, k, 3] = np.interp(t, t_s, poses[:, k, 3])
    out[:, :3, :3] = Slerp(t_s, Rotation.from_matrix(poses[:, :3, :3]))(t).as_matrix()
    return t - t_s[0], out


def device_to_headset(rig: Rig, aria: Rig | None = None) -> np.ndarray:
    """T_device_headset [4, 4]: Aria's device frame to ``rig``'s headset worn on the same
    head (module doc)."""
    aria = aria or load_rig("aria")
    T_cpf_device = aria.camera(DEVICE_CAMERA).T_headset_camera
    T_device_cpf = np.linalg.inv(T_cpf_device)
    return T_device_cpf @ np.linalg.inv(aria.T_head_headset) @ rig.T_head_headset


def headset_trajectory(
    path: str | Path, rig: Rig | str = "aria", fps: float = 30.0, reader: str = "auto"
) -> HeadsetTrajectory:
    """The trajectory of ``path`` as ``rig``'s headset poses at ``fps`` in a z-up world
    (module doc)."""
    rig = load_rig(rig) if isinstance(rig, str) else rig
    samples = read_closed_loop_trajectory(path, reader)
    A = np.eye(4)
    A[:3, :3] = gravity_alignment(samples.gravity_world)
    t_s, T_world_device = resample((samples.t_us - samples.t_us[0]) * 1e-6, samples.T_world_device, fps)
    if len(t_s) < 2:
        raise InputError(
            samples.path,
            f"spans {1e3 * (samples.t_us[-1] - samples.t_us[0]) * 1e-6:.1f} ms: shorter than two frames at {fps:g} fps",
        )
    poses = A @ T_world_device @ device_to_headset(rig)
    return HeadsetTrajectory(
        samples.path, samples.reader, rig.name, float(fps), t_s, poses, len(samples), samples.gravity_world.mean(axis=0)
    )


__all__ = [
    "HeadsetTrajectory",
    "MpsSamples",
    "device_to_headset",
    "find_trajectory_file",
    "gravity_alignment",
    "headset_trajectory",
    "read_closed_loop_trajectory",
    "resample",
]
