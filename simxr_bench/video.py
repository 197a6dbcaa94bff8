"""Videos of the simulated humanoid: MuJoCo's own offscreen renderer, MP4 and GIF files.

* :func:`render_humanoid_frames` draws the humanoid of
  :func:`~simxr_bench.sim.humanoid.humanoid_for` at each qpos with
  ``mujoco.Renderer`` (OSMesa on a CPU machine, EGL with a GPU: see
  :mod:`simxr_bench.gl`), from a tracking camera: it looks at the pelvis's
  ground position from a fixed direction (azimuth :data:`AZIMUTH_DEG`,
  elevation :data:`ELEVATION_DEG`, :data:`DISTANCE_M` away) at a fixed height,
  so a fall shows as the body leaving the frame's middle downwards. A second
  track (``beside``: e.g. the reference) is drawn on the right, each panel
  following its own pelvis, labelled "simulated" and "reference". Shadows and
  reflections are off (a third of the time on OSMesa).
* :func:`write_video` writes ``stem.mp4`` (H.264, yuv420p, so browsers play it;
  through the ``ffmpeg`` binary, or imageio-ffmpeg's when that is installed)
  and always ``stem.gif`` (Pillow), each atomically.

Same inputs, same bytes: the renderer is deterministic and the encoders run
single-threaded with bit-exact flags.
"""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import cv2
import mujoco
import numpy as np
from PIL import Image

from simxr_data.atomic import atomic_write_bytes

from .sim.humanoid import humanoid_for

AZIMUTH_DEG = 150.0  # MuJoCo free camera: the humanoid's front-left at rest (it faces +x)
ELEVATION_DEG = -15.0
DISTANCE_M = 3.2
LOOK_HEIGHT_M = 0.85  # height of the tracked point above the pelvis's ground position
LABELS = ("simulated", "reference")


def _look_at(qpos: np.ndarray) -> np.ndarray:
    return np.array([qpos[0], qpos[1], LOOK_HEIGHT_M])


def _renderer(model, size: tuple[int, int]):
    width, height = int(size[0]), int(size[1])
    vis = model.vis.global_
    vis.offwidth, vis.offheight = max(vis.offwidth, width), max(vis.offheight, height)  # the offscreen buffer
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as exc:  # a GL backend that cannot run here
        raise RuntimeError(
            f"mujoco.Renderer cannot start (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}): {exc}; "
            "headless machines need MUJOCO_GL=osmesa (libosmesa6) or egl (a GPU), set before "
            "mujoco is imported"
        ) from exc


def _label(frame: np.ndarray, text: str) -> None:
    for colour, width in (((0, 0, 0), 3), ((255, 255, 255), 1)):
        cv2.putText(frame, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, width, cv2.LINE_AA)


def render_humanoid_frames(
    qpos: np.ndarray, beside: np.ndarray | None = None, size: tuple[int, int] = (320, 240), skeleton=None
) -> np.ndarray:
    """Frames [T, H, W, 3] uint8 (RGB) of the humanoid at each ``qpos`` [T, 76] (MuJoCo
    layout, :mod:`simxr_bench.sim.humanoid`), ``size`` = (W, H) pixels per panel; with
    ``beside`` [T', 76] (the reference), [T, H, 2 W, 3]: simulated left, ``beside``
    right (its last pose held if shorter), labelled. ``skeleton``: the
    :class:`~simxr_data.skeleton.Skeleton` whose humanoid to draw (default: the mean shape)."""
    qpos = np.asarray(qpos, dtype=np.float64)
    if qpos.ndim != 2 or qpos.shape[1] != 76:
        raise ValueError(f"qpos must be [T, 76], got {list(qpos.shape)}")
    tracks = [qpos]
    if beside is not None:
        beside = np.asarray(beside, dtype=np.float64)
        if beside.ndim != 2 or beside.shape[1] != 76 or not len(beside):
            raise ValueError(f"beside must be [T, 76], got {list(beside.shape)}")
        tracks.append(beside[np.minimum(np.arange(len(qpos)), len(beside) - 1)])
    model = humanoid_for(skeleton).model
    width, height = int(size[0]), int(size[1])
    out = np.zeros((len(qpos), height, width * len(tracks), 3), np.uint8)
    renderer = _renderer(model, (width, height))
    try:
        data = mujoco.MjData(model)
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.azimuth, camera.elevation, camera.distance = AZIMUTH_DEG, ELEVATION_DEG, DISTANCE_M
        for p, track in enumerate(tracks):
            for t, q in enumerate(track):
                data.qpos[:] = q
                mujoco.mj_forward(model, data)
                camera.lookat[:] = _look_at(q)
                renderer.update_scene(data, camera)
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
                out[t, :, p * width : (p + 1) * width] = renderer.render()
    finally:
        renderer.close()
    if beside is not None:
        for frame in out:
            left, right = frame[:, :width], frame[:, width:]
            _label(left, LABELS[0]), _label(right, LABELS[1])
            frame[:, width - 1 : width + 1] = 255  # a white seam between the panels
    return out


def _ffmpeg() -> str | None:
    exe = shutil.which("ffmpeg")
    if exe:
        return exe
    try:
        import imageio_ffmpeg  # optional

        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return None


def encode_mp4(frames: np.ndarray, fps: float, ffmpeg: str) -> bytes:
    """H.264 (yuv420p, even size: padded with black) MP4 bytes of RGB ``frames`` [T, H, W, 3].
    Raises RuntimeError with ffmpeg's last line if it fails."""
    _, h, w, _ = frames.shape
    with tempfile.TemporaryDirectory() as tmp:  # +faststart needs a seekable output, not a pipe
        path = Path(tmp) / "video.mp4"
        cmd = [
            ffmpeg,
            "-hide_banner",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
            f"{w}x{h}",
            "-r",
            f"{fps:g}",
            "-i",
            "-",
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-c:v",
            "libx264",
            "-preset",
            "medium",
            "-crf",
            "23",
            "-pix_fmt",
            "yuv420p",
            "-threads",
            "1",
            "-movflags",
            "+faststart",
            "-map_metadata",
            "-1",
            "-fflags",
            "+bitexact",
            "-flags:v",
            "+bitexact",
            "-f",
            "mp4",
            str(path),
        ]
        res = subprocess.run(
            cmd, check=False, input=np.ascontiguousarray(frames, np.uint8).tobytes(), capture_output=True
        )
        if res.returncode != 0 or not path.is_file():
            lines = res.stderr.decode(errors="replace").strip().splitlines()
            raise RuntimeError(f"ffmpeg failed: {lines[-1] if lines else res.returncode}")
        return path.read_bytes()


def encode_gif(frames: np.ndarray, fps: float) -> bytes:
    """Looping GIF bytes of RGB ``frames`` [T, H, W, 3] (Pillow; each frame its own
    adaptive palette; frame durations rounded to GIF's 10 ms)."""
    images = [
        Image.fromarray(np.ascontiguousarray(f, np.uint8)).quantize(colors=128, dither=Image.Dither.NONE)
        for f in frames
    ]
    buf = io.BytesIO()
    duration = max(20, round(100.0 / fps) * 10)  # ms; browsers slow frames under 20 ms down
    images[0].save(
        buf, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0, optimize=False
    )
    return buf.getvalue()


def write_video(frames: np.ndarray, stem: Path, fps: float) -> list[Path]:
    """Write RGB ``frames`` [T, H, W, 3] uint8 as ``stem.mp4`` (when an ffmpeg is found;
    a failed encode is a warning) and ``stem.gif`` (always); returns the paths written
    (MP4 first)."""
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or not len(frames):
        raise ValueError(f"frames must be [T, H, W, 3] with T > 0, got {list(frames.shape)}")
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    written = []
    ffmpeg = _ffmpeg()
    if ffmpeg is None:
        warnings.warn("no ffmpeg binary (nor imageio-ffmpeg) found: writing the GIF only", stacklevel=2)
    else:
        try:
            data = encode_mp4(frames, fps, ffmpeg)
        except (RuntimeError, OSError) as exc:
            warnings.warn(f"{stem}.mp4 not written: {exc}", stacklevel=2)
        else:
            mp4 = stem.with_name(stem.name + ".mp4")
            atomic_write_bytes(mp4, data)
            written.append(mp4)
    gif = stem.with_name(stem.name + ".gif")
    atomic_write_bytes(gif, encode_gif(frames, fps))
    written.append(gif)
    return written
