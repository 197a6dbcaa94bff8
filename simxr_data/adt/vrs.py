"""The SLAM cameras of an ADT sequence's ``video.vrs``: images, capture times, calibration.

Read with projectaria_tools' VRS data provider. Streams 1201-1
(camera-slam-left) and 1201-2 (camera-slam-right) hold 640x480 monochrome
images, captured together (their device-time stamps differ by microseconds);
frame i of the recording is image i of both streams. The factory calibration
is the file's ``calib_json`` tag, turned into a rig by
:func:`~simxr_data.rig.aria.rig_from_calibration_doc` (headset frame
= CPF); ``T_device_cpf`` is projectaria's own ``get_transform_device_cpf()``.
Times are device time in ns, the time base of ADT's skeletons and trajectory.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..rig import Rig
from ..rig.aria import DEFAULT_CAMERAS, rig_from_calibration_doc

VRS_NAME = "video.vrs"
SLAM_STREAMS: dict[str, str] = {"camera-slam-left": "1201-1", "camera-slam-right": "1201-2"}
MAX_STREAM_SKEW_NS = 1_000_000  # images of one frame must be captured within 1 ms of each other


@dataclass(eq=False)
class SlamRecording:
    """An open ``video.vrs``: per frame i, the SLAM images ``image(label, i)``.

    Attributes:
        path: the VRS file.
        rig: its SLAM cameras in the CPF headset frame (the file's calibration).
        T_device_cpf: [4, 4] the CPF in the device frame (m).
        t_ns: [N] capture time of each frame (device time, ns; first camera's).
    """

    path: Path
    rig: Rig
    T_device_cpf: np.ndarray
    t_ns: np.ndarray
    _provider: Any
    _streams: dict[str, Any]

    @property
    def labels(self) -> tuple[str, ...]:
        return self.rig.labels

    def image(self, label: str, index: int) -> np.ndarray:
        """Frame ``index`` of camera ``label``: [480, 640] uint8, as recorded (sideways)."""
        data, _ = self._provider.get_image_data_by_index(self._streams[label], int(index))
        image = data.to_numpy_array()
        if image.ndim != 2 or image.dtype != np.uint8:
            raise InputError(
                self.path, f"{label} frame {index}: expected a monochrome 8-bit image, got {image.dtype} {image.shape}"
            )
        return image


def open_slam_recording(folder: str | Path, cameras: tuple[str, ...] = DEFAULT_CAMERAS) -> SlamRecording:
    """Open ``folder/video.vrs`` (raises :class:`InputError` naming the file and the problem)."""
    path = Path(folder) / VRS_NAME
    if not path.is_file():
        raise InputError(Path(folder), f"no {VRS_NAME} (the SLAM images and the calibration come from it)")
    return open_slam_vrs(path, cameras)


def open_slam_vrs(path: str | Path, cameras: tuple[str, ...] = DEFAULT_CAMERAS) -> SlamRecording:
    """Open any Aria VRS file holding the SLAM streams and a factory calibration (raises
    :class:`InputError` naming the file and the problem)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "not found (expected an Aria VRS file)")
    try:
        from projectaria_tools.core import data_provider
        from projectaria_tools.core.sensor_data import TimeDomain
        from projectaria_tools.core.stream_id import StreamId
    except ImportError:
        raise InputError(path, "reading VRS files needs projectaria-tools: pip install 'simxr[aria]'") from None

    with _quiet_stderr() as log:
        provider = data_provider.create_vrs_data_provider(str(path))
    if provider is None:
        raise InputError(path, f"projectaria_tools cannot open this VRS file ({log.last_line()})")
    available = {str(s) for s in provider.get_all_streams()}
    for label in cameras:  # before the calibration: a VRS of other streams says so, not that it lacks one
        sid = SLAM_STREAMS.get(label)
        if sid is None or sid not in available:
            raise InputError(path, f"no SLAM image stream for {label} (streams: {', '.join(sorted(available))})")
    try:
        doc = json.loads(provider.get_file_tags()["calib_json"])
    except (KeyError, ValueError) as exc:
        raise InputError(path, f"no readable factory calibration (calib_json tag): {exc}") from None
    rig = rig_from_calibration_doc(doc, path, cameras, origin_text=f"{path.parent.name}/{path.name}")
    streams, times = {}, []
    for label in cameras:
        streams[label] = StreamId(SLAM_STREAMS[label])
        times.append(np.asarray(provider.get_timestamps_ns(streams[label], TimeDomain.DEVICE_TIME), np.int64))
    n = min(len(t) for t in times)
    if n == 0:
        raise InputError(path, "the SLAM streams hold no images")
    skew = max(int(np.abs(t[:n] - times[0][:n]).max()) for t in times)
    if skew > MAX_STREAM_SKEW_NS:
        raise InputError(path, f"SLAM images of one frame are {skew / 1e6:.1f} ms apart; expected synchronised cameras")
    T_device_cpf = np.asarray(provider.get_device_calibration().get_transform_device_cpf().to_matrix(), np.float64)
    return SlamRecording(path, rig, T_device_cpf, times[0][:n], provider, streams)


_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")  # terminal colour codes in native logs


class _Log:
    def __init__(self) -> None:
        self.text = ""

    def last_line(self) -> str:
        lines = [ln.strip() for ln in _ANSI.sub("", self.text).splitlines() if ln.strip()]
        return lines[-1] if lines else "no message"


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[_Log]:
    """Collect what native code writes to stderr (projectaria_tools logs every stream it
    opens) instead of showing it; the caller reports it where opening fails."""
    log = _Log()
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield log
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            log.text = tmp.read().decode("utf-8", "replace")


# ------------------------------------------------------------------ rendered depth
DEPTH_WITH_BODY = "depth_images_with_skeleton.vrs"
DEPTH_SCENE = "depth_images.vrs"
#: ADT's depth VRS files carry no labels: stream 345-2 is rendered for camera-slam-left and
#: 345-3 for camera-slam-right (345-1: camera-rgb); checked on the sample by reprojecting one
#: camera's depth into the other and the fitted arms onto the body pixels.
DEPTH_STREAMS: dict[str, str] = {"camera-slam-left": "345-2", "camera-slam-right": "345-3"}
MAX_DEPTH_SKEW_NS = 1_000_000


@dataclass(eq=False)
class DepthRecording:
    """ADT's rendered depth of the SLAM cameras: the digital-twin scene with and without the
    wearer's body mesh, z-depth along the optical axis (m, 0 = nothing), raw (sideways)
    image layout; ``t_ns`` [N] their capture times per camera label."""

    t_ns: dict[str, np.ndarray]
    _with_body: Any
    _scene: Any
    _streams: dict[str, Any]

    def covers(self, label: str, t_ns: np.ndarray) -> bool:
        """Whether a depth image was rendered within 1 ms of every time in ``t_ns``."""
        _, skew = _nearest(self.t_ns[label], np.asarray(t_ns, np.int64))
        return bool(np.all(skew <= MAX_DEPTH_SKEW_NS))

    def at(self, label: str, t_ns: int) -> tuple[np.ndarray, np.ndarray] | None:
        """(with body, scene only) [480, 640] float32 m at capture time ``t_ns``, or None if
        no depth image was rendered within 1 ms of it."""
        index, skew = _nearest(self.t_ns[label], np.array([t_ns], np.int64))
        if skew[0] > MAX_DEPTH_SKEW_NS:
            return None
        i, sid = int(index[0]), self._streams[label]
        return tuple(
            np.asarray(p.get_image_data_by_index(sid, i)[0].to_numpy_array(), np.float32) / 1000.0
            for p in (self._with_body, self._scene)
        )  # type: ignore[return-value]


def _nearest(times: np.ndarray, t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the nearest of the sorted ``times`` [N] to each of ``t_ns`` [T], and the gap (ns);
    the gap is huge where ``times`` is empty."""
    if len(times) == 0:
        return np.zeros(len(t_ns), int), np.full(len(t_ns), np.iinfo(np.int64).max)
    right = np.clip(np.searchsorted(times, t_ns), 0, len(times) - 1)
    left = np.maximum(right - 1, 0)
    index = np.where(np.abs(times[left] - t_ns) < np.abs(times[right] - t_ns), left, right)
    return index, np.abs(times[index] - t_ns)


def open_depth_recording(folder: str | Path, cameras: tuple[str, ...] = DEFAULT_CAMERAS) -> DepthRecording | None:
    """The folder's rendered depth, or None where either depth file is absent (optional in ADT)."""
    folder = Path(folder)
    paths = [folder / DEPTH_WITH_BODY, folder / DEPTH_SCENE]
    if not all(p.is_file() for p in paths):
        return None
    from projectaria_tools.core import data_provider
    from projectaria_tools.core.sensor_data import TimeDomain
    from projectaria_tools.core.stream_id import StreamId

    providers = []
    for path in paths:
        with _quiet_stderr() as log:
            provider = data_provider.create_vrs_data_provider(str(path))
        if provider is None:
            raise InputError(path, f"projectaria_tools cannot open this VRS file ({log.last_line()})")
        providers.append(provider)
    streams, times = {}, {}
    for label in cameras:
        sid = DEPTH_STREAMS.get(label)
        for path, provider in zip(paths, providers):
            if sid is None or sid not in {str(s) for s in provider.get_all_streams()}:
                raise InputError(path, f"no depth stream for {label}")
        streams[label] = StreamId(sid)
        times[label] = np.asarray(providers[0].get_timestamps_ns(streams[label], TimeDomain.DEVICE_TIME), np.int64)
        other = np.asarray(providers[1].get_timestamps_ns(streams[label], TimeDomain.DEVICE_TIME), np.int64)
        if len(other) != len(times[label]) or np.any(other != times[label]):
            raise InputError(paths[1], f"{label}: its depth images are not at the times of {DEPTH_WITH_BODY}'s")
    return DepthRecording(times, providers[0], providers[1], streams)
