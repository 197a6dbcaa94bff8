"""A trained method driven by a real headset trajectory alone (``eval <method> --headset-trajectory``).

As the SimXR paper's real-world test of a headset without body ground truth:

1. the trajectory (an Aria MPS closed-loop trajectory, :mod:`.mps`) becomes the
   method's rig's headset poses at 30 fps in a z-up world;
2. the real-data protocol (:mod:`.protocol`, :class:`.headset_stream.HeadsetStream`)
   lifts it so frame 0's implied head stands at the mean body's standing head
   height; the mean body starts standing under the first headset pose;
3. the method runs closed loop (:func:`~simxr_bench.rollout.policy.run_policy`),
   seeing the headset and its simulated body only. A method that reads images gets
   none: its image input is zeroed as in the no-vision ablation (the image latent
   is zeros, the backbone is not run; :func:`zero_vision`), and the result says so.
   After a fall (SimXR's rule: the simulated headset more than 0.5 m from the real
   one) the humanoid is reset standing under the headset and the run goes on;
4. scoring, of the simulated headset (the simulated Head through the rig's mount)
   against the real (lifted) headset positions: **Succ** (within 0.5 m at every
   frame), the **head error** (mean and max distance, mm), **vel** (mm/frame) and
   **acc** (mm/frame^2) errors as :mod:`simxr_bench.metrics` defines them, over the
   frames up to the fall (``until fall``: all of them where it succeeds) and over
   every frame with the resets (``all frames``);
5. a video of the avatar (:mod:`simxr_bench.video`).

The file written is :data:`FORMAT` version :data:`VERSION`
(:meth:`HeadsetEval.to_dict`).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

from simxr_data.atomic import atomic_write_bytes
from simxr_data.errors import InputError
from simxr_data.rig import load_rig

from ..checkpoint import checkpoint_file
from ..metrics import acc_error, g_mpjpe, vel_error
from ..policies.base import Policy
from ..policies.registry import load_policy
from ..policies.simxr.model import parameter_count
from ..rollout.policy import run_policy
from ..sim.batched import BatchedEnv
from ..sim.humanoid import humanoid_for
from ..sim.real_protocol import MEAN_SKELETON, standing_head_height
from ..sim.state import HEAD
from ..video import render_humanoid_frames, write_video
from .headset_stream import HeadsetStream
from .mps import HeadsetTrajectory, headset_trajectory

FORMAT = "simxr-headset-eval"
VERSION = 1
SUCCESS_DISTANCE = 0.5  # m, SimXR's rule
VIDEO_SIZE = (320, 240)


@dataclass(frozen=True)
class HeadRow:
    """Head errors over a set of frames (mm, mm/frame, mm/frame^2)."""

    label: str  # "until fall" | "all frames"
    frames: int
    head_error: float  # mean distance of the simulated headset to the real one
    head_error_max: float
    vel: float
    acc: float


@dataclass
class HeadsetEval:
    """A method's run on a headset trajectory (module doc); ``to_dict`` is the file's content."""

    method: str
    source: dict  # checkpoint, trajectory, protocol
    frames: int
    success: bool
    fall_frame: int | None  # first frame beyond 0.5 m; None: success
    resets: int
    rows: list[HeadRow]
    images_zeroed: bool
    video: list[str] = field(default_factory=list)
    video_note: str = ""
    speed: dict = field(default_factory=dict)
    model: dict = field(default_factory=dict)

    @property
    def succ(self) -> float:
        return 1.0 if self.success else 0.0

    def to_dict(self) -> dict:
        return {
            "format": FORMAT,
            "version": VERSION,
            "method": self.method,
            "source": self.source,
            "model": self.model,
            "frames": self.frames,
            "succ": self.succ,
            "success": self.success,
            "fall_frame": self.fall_frame,
            "resets": self.resets,
            "rows": [asdict(r) for r in self.rows],
            "images_zeroed": self.images_zeroed,
            "video": self.video,
            "video_note": self.video_note,
            "speed": self.speed,
        }

    def save(self, path: str | Path) -> None:
        atomic_write_bytes(Path(path), json.dumps(self.to_dict(), indent=1).encode())

    def to_markdown(self) -> str:
        src, traj = self.source, self.source.get("trajectory", {})
        lines = [
            f"{self.method} ({src.get('checkpoint')}) driven by the headset trajectory {traj.get('path')}",
            "",
            (
                f"{self.frames} frames at {traj.get('fps', 30):g} fps ({traj.get('duration_s', 0):.2f} s, "
                f"{traj.get('samples')} samples read by {traj.get('reader')}); headset lifted "
                f"{1000 * src.get('protocol', {}).get('height_shift_m', 0.0):.0f} mm to the mean body's "
                f"standing head height ({src.get('protocol', {}).get('standing_head_height_m', 0.0):.3f} m)."
            ),
        ]
        if self.images_zeroed:
            lines.append(
                "Images: none in a headset trajectory; this method's image input is zeroed as in the "
                "no-vision ablation."
            )
        fall = "none" if self.fall_frame is None else f"frame {self.fall_frame} ({self.resets} reset(s))"
        lines += [
            "",
            (
                f"Succ: {100 * self.succ:.0f} % (simulated head within {SUCCESS_DISTANCE} m of the real "
                f"headset at every frame); first fall: {fall}"
            ),
            "",
            "| frames | n | head error (mm) | max (mm) | acc (mm/frame²) | vel (mm/frame) |",
            "|---|---|---|---|---|---|",
        ]
        for r in self.rows:
            lines.append(
                f"| {r.label} | {r.frames} | {r.head_error:.1f} | {r.head_error_max:.1f} | {r.acc:.2f} | {r.vel:.2f} |"
            )
        lines += ["", ("video: " + ", ".join(self.video)) if self.video else f"video: {self.video_note or 'none'}"]
        sp = self.speed
        if sp:
            lines.append(
                f"speed: {sp['steps_per_second']:.1f} control steps/s (network "
                f"{100 * sp['policy_share']:.0f} % of the time)"
            )
        return "\n".join(lines)


# ------------------------------------------------------------------ pieces
def zero_vision(policy: Policy) -> bool:
    """Run ``policy`` without images, its image latent zeros as in the no-vision ablation:
    its configurations (``config``, and KinPoly-v's ``network``) are copied with
    ``vision=False``, so no images are asked for and the network's image latent is zeros
    (the weights are unchanged). Returns whether the policy read images before."""
    if not policy.uses_images:
        return False
    for name in ("config", "network"):
        cfg = getattr(policy, name, None)
        if is_dataclass(cfg) and "vision" in {f.name for f in fields(cfg)}:
            setattr(policy, name, replace(cfg, vision=False))
    if policy.uses_images:
        raise ValueError(f"cannot zero the image input of {policy.name!r}")
    return True


def simulated_headset(qpos: np.ndarray, T_head_headset: np.ndarray, skeleton=MEAN_SKELETON) -> np.ndarray:
    """T_world_headset [T, 4, 4] of the simulated Head at qpos [T, 76] through the mount."""
    humanoid = humanoid_for(skeleton)
    model, data = humanoid.model, humanoid.new_data()
    out = np.tile(np.eye(4), (qpos.shape[0], 1, 1))
    for t in range(qpos.shape[0]):
        data.qpos[:] = qpos[t]
        mujoco.mj_kinematics(model, data)
        out[t, :3, :3] = data.xmat[HEAD + 1].reshape(3, 3)
        out[t, :3, 3] = data.xpos[HEAD + 1]
    return out @ np.asarray(T_head_headset)


def head_row(label: str, sim: np.ndarray, real: np.ndarray) -> HeadRow:
    """Errors of simulated headset positions [T, 3] against real ones [T, 3] (m in, mm out): the
    distance, vel and acc of :mod:`simxr_bench.metrics` (G-MPJPE's, vel's and acc's functions) of
    the one point, every frame kept."""
    one = ([0], 0)  # the headset as a skeleton of one joint, its own anchor
    sim, real = sim[:, None], real[:, None]
    dist, vel, acc = (f(sim, real, *one) for f in (g_mpjpe, vel_error, acc_error))

    def mean(v: np.ndarray) -> float:
        return float(v.mean()) if v.size else float("nan")

    return HeadRow(
        label, int(sim.shape[0]), mean(dist), float(dist.max()) if dist.size else float("nan"), mean(vel), mean(acc)
    )


# ------------------------------------------------------------------ the evaluation
def evaluate_headset_trajectory(
    method: str,
    checkpoint: str | Path,
    trajectory: str | Path | HeadsetTrajectory,
    threads: int = 1,
    device: str = "cpu",
    video: str | Path | None = None,
    progress: bool = True,
) -> HeadsetEval:
    """Run the ``method`` checkpoint on a headset trajectory and score it (module doc).
    ``trajectory``: an MPS closed-loop trajectory (file or folder) or one already read
    (:func:`.mps.headset_trajectory`, in the checkpoint's rig's headset frame).
    ``video``: path stem of the avatar's video (None: none)."""
    import torch

    torch.set_num_threads(threads)
    policy, ckpt = load_policy(checkpoint, method)
    policy.model.to(device)
    where = checkpoint_file(checkpoint)
    rig = load_rig(ckpt.rig or "aria")
    traj = trajectory if isinstance(trajectory, HeadsetTrajectory) else headset_trajectory(trajectory, rig)
    if traj.rig != rig.name:
        raise InputError(traj.path, f"is in the {traj.rig!r} rig's headset frame; {where} was trained on {rig.name!r}")
    zeroed = zero_vision(policy)
    stream = HeadsetStream(traj.T_world_headset, rig.T_head_headset, traj.fps, "headset")
    start = time.perf_counter()
    bar = tqdm(total=1, desc="headset trajectory", unit="run", disable=not progress)
    with BatchedEnv(1, 0, rig=None) as env:
        (episode,), timing = run_policy(
            env, stream, policy, [stream.name], continue_after_fall=True, progress=bar.update
        )
    bar.close()
    sim = simulated_headset(episode.qpos, rig.T_head_headset)[:, :3, 3]
    real = stream.headset_pose[:, :3, 3]
    n = episode.frames if episode.fall_frame is None else episode.fall_frame + 1
    rows = [head_row("until fall", sim[:n], real[:n]), head_row("all frames", sim, real)]
    count, mb = parameter_count(policy.model)
    source = {
        "checkpoint": str(where),
        "epoch": ckpt.epoch,
        "samples": ckpt.samples,
        "trained_on": ckpt.dataset,
        "rig": rig.name,
        "trajectory": {
            "path": str(Path(traj.path).resolve()),
            "reader": traj.reader,
            "samples": traj.samples,
            "fps": traj.fps,
            "frames": traj.num_frames,
            "duration_s": traj.duration_s,
            "gravity_world": [float(g) for g in traj.gravity_world],
            "frames_convention": "device = camera-slam-left; headset = the rig's headset on the head "
            "that wears the Aria CPF; world z up (gravity)",
        },
        "protocol": {
            "name": "real",
            "body": "mean",
            "standing_head_height_m": standing_head_height(),
            "height_shift_m": stream.height_shift,
            "reference": "the mean body's standing pose under the headset (evaluator only)",
        },
    }
    result = HeadsetEval(
        policy.name,
        source,
        episode.frames,
        episode.success,
        episode.fall_frame,
        episode.resets,
        rows,
        zeroed,
        speed={
            "steps_per_second": timing.steps_per_second,
            "steps": timing.steps,
            "seconds": timing.seconds,
            "policy_share": timing.policy_seconds / max(timing.seconds, 1e-9),
            "wall_seconds": time.perf_counter() - start,
        },
        model={
            "parameters": count,
            "size_mb": mb,
            "physics": True,
            "config": ckpt.config,
            "vision_trained": bool(ckpt.config.get("vision", True)),
        },
    )
    if video is not None:
        result.video, result.video_note = write_avatar_video(episode.qpos, Path(video), traj.fps)
    else:
        result.video_note = "not asked for (--out or --video writes one)"
    return result


def write_avatar_video(qpos: np.ndarray, stem: Path, fps: float) -> tuple[list[str], str]:
    """The avatar's video (:mod:`simxr_bench.video`) at ``stem``; returns (paths, note: empty)."""
    frames = render_humanoid_frames(qpos, beside=None, size=VIDEO_SIZE, skeleton=MEAN_SKELETON)
    stem.parent.mkdir(parents=True, exist_ok=True)
    return [str(p) for p in write_video(frames, stem, fps)], ""


__all__ = [
    "FORMAT",
    "VERSION",
    "HeadRow",
    "HeadsetEval",
    "evaluate_headset_trajectory",
    "head_row",
    "simulated_headset",
    "write_avatar_video",
    "zero_vision",
]
