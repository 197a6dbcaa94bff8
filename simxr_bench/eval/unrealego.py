"""Evaluation of a trained UnrealEgo: per-frame 3D joints from the images alone, no simulation.

Every frame of every sequence of the split is estimated in the headset frame
(:class:`SequenceEstimate`); :meth:`SequenceEstimate.global_joints` places the
joints in the world with the recorded headset pose when a caller wants them.
Scoring reuses the methods' table (:func:`~.method.score_episodes`, the
paper's 11 joints and all 24): device-relative MPJPE (each skeleton's head
subtracted), PA-MPJPE, acc and vel in mm, per-joint PA-MPJPE and the in-frame
analysis. There is no Succ and no G-MPJPE (the paper's Table 2 leaves both
empty for UnrealEgo: its pose lives in the device frame), so both are None in
the table; with no fall, every frame counts, and the rows keep the ``all`` /
``until fall`` labels the report reads. As for every method, the first frame of
each sequence is left out of the position errors.

The file written is the ``simxr-eval`` format (version 1) of
:class:`~.method.MethodTable`, which ``simxr-bench report`` reads;
``model.physics`` is false. Its trajectories sidecar (:mod:`.sidecar`) holds the
estimated world joints per frame and no qpos.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from simxr_data.errors import InputError

from ..checkpoint import TrainingCheckpoint, checkpoint_file, load_checkpoint
from ..policies.simxr.model import parameter_count
from ..policies.unrealego.config import UnrealEgoConfig
from ..policies.unrealego.data import global_joints
from ..policies.unrealego.model import UnrealEgoNet
from ..sensors import SensorStream
from ..train.unrealego import METHOD, check_fits
from .method import MethodTable, episode_scores, score_episodes
from .policy_rollout import PolicyEpisode


@dataclass(frozen=True)
class SequenceEstimate:
    """One sequence's estimate: joints [T, 24, 3] in the headset frame (m) and the
    recorded headset poses T_world_headset [T, 4, 4]."""

    name: str
    joints_headset: np.ndarray
    T_world_headset: np.ndarray

    def global_joints(self) -> np.ndarray:
        """[T, 24, 3] world joints (m): the estimate placed with the recorded headset pose."""
        return global_joints(self.joints_headset, self.T_world_headset)


def load_estimator(path: str | Path) -> tuple[UnrealEgoNet, TrainingCheckpoint]:
    """The trained network (eval mode, CPU) of a run folder or checkpoint file."""
    ckpt = load_checkpoint(path, METHOD)
    try:
        model = UnrealEgoNet(UnrealEgoConfig.from_dict(ckpt.config))
        model.load_state_dict(ckpt.model)
    except (RuntimeError, TypeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(
            checkpoint_file(path),
            f"does not fit this toolkit's UnrealEgo network (written by another version?): {first}",
        ) from None
    return model.eval(), ckpt


@torch.no_grad()
def estimate_joints(model: UnrealEgoNet, images: np.ndarray, batch: int = 64) -> np.ndarray:
    """Headset-frame joints [T, 24, 3] (m, float64) of images [T, V, h, w] uint8."""
    device = next(model.parameters()).device
    out = []
    for i in range(0, images.shape[0], batch):
        joints, _ = model(torch.from_numpy(np.ascontiguousarray(images[i : i + batch])).to(device))
        out.append(joints.double().cpu().numpy())
    return np.concatenate(out) if out else np.zeros((0, 24, 3))


def estimate_sequence(model: UnrealEgoNet, stream: SensorStream, name: str, batch: int = 64) -> SequenceEstimate:
    """The estimate of every frame of sequence ``name``."""
    s = stream.sensors(name)
    return SequenceEstimate(name, estimate_joints(model, s.images, batch), s.headset_pose)


def evaluate_unrealego(
    model: UnrealEgoNet, stream: SensorStream, sequences: list[str], batch: int = 64, progress: bool = True
) -> MethodTable:
    """Estimate and score ``sequences`` (module doc); ``source`` and ``model`` are left to the caller."""
    model.eval()
    episodes, seconds, frames = [], 0.0, 0
    for name in tqdm(sequences, desc="evaluating", unit="seq", disable=not progress):
        start = time.perf_counter()
        est = estimate_sequence(model, stream, name, batch)
        seconds += time.perf_counter() - start
        frames += est.joints_headset.shape[0]
        episodes.append(PolicyEpisode(name, est.joints_headset.shape[0], est.global_joints(), None, 0))
    rows, per_joint, analysis = score_episodes(episodes, stream)
    rows = [replace(r, succ=None, g_mpjpe=None) for r in rows if r.label == "all" and r.scoring == "until fall"]
    speed = {
        "frames_per_second": frames / seconds if seconds > 0 else float("nan"),
        "frames": frames,
        "seconds": seconds,
        "batch": batch,
    }
    scores = episode_scores(episodes, stream)
    eps = [{"name": e.name, "frames": e.frames, **scores[e.name]} for e in episodes]
    return MethodTable(METHOD, {}, rows, per_joint, analysis, speed, eps, trajectories=episodes)


def evaluate_checkpoint(
    checkpoint: str | Path,
    dataset: str | Path,
    split: str = "test",
    batch: int = 64,
    threads: int = 1,
    progress: bool = True,
    device: str = "cpu",
    feasible_only: bool = False,
) -> MethodTable:
    """The library function behind ``eval unrealego``: load, check that checkpoint and
    dataset fit (rig, views, image size), evaluate, label the table with its sources."""
    torch.set_num_threads(threads)
    model, ckpt = load_estimator(checkpoint)
    where = checkpoint_file(checkpoint)
    stream = SensorStream(dataset)
    if ckpt.rig != stream.rig_name:
        raise InputError(
            where,
            f"was trained on the {ckpt.rig!r} rig; {dataset} is {stream.rig_name!r}: "
            "evaluate on a dataset of the same rig",
        )
    check_fits(model.config, stream, where)
    sequences = stream.require_split(split, feasible_only)
    table = evaluate_unrealego(model.to(device), stream, sequences, batch, progress)
    count, mb = parameter_count(model)
    table.source = {
        "checkpoint": str(where),
        "epoch": ckpt.epoch,
        "samples": ckpt.samples,
        "train_seconds": ckpt.train_seconds,
        "train_steps": int(ckpt.sampler.get("steps", 0)) if isinstance(ckpt.sampler, dict) else None,
        "split": split,
        "feasible_only": feasible_only,
        "dataset": stream.identity(),
        "trained_on": ckpt.dataset,
    }
    table.model = {
        "parameters": count,
        "size_mb": mb,
        "physics": False,
        "config": ckpt.config,
        "train_config": ckpt.train_config,
    }
    return table


def _f(v: float | None, digits: int = 1) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def table_markdown(table: MethodTable) -> str:
    """The table as markdown (Succ and G-MPJPE shown as "-")."""
    src = table.source
    lines = [
        f"{table.method} on {src.get('dataset', {}).get('root', '?')} ({src.get('split')})",
        "",
        "| joints | seq | frames | Succ | G-MPJPE | MPJPE | PA-MPJPE | acc | vel |",
        "|" + "---|" * 9,
    ]
    for r in table.rows:
        lines.append(
            f"| {r.joints} | {r.sequences} | {r.frames} | {_f(r.succ)} | {_f(r.g_mpjpe)} | {_f(r.mpjpe)} "
            f"| {_f(r.pa_mpjpe)} | {_f(r.acc, 2)} | {_f(r.vel, 2)} |"
        )
    lines += [
        "",
        "PA-MPJPE per joint (mm): " + ", ".join(f"{k} {_f(v)}" for k, v in table.per_joint.items()),
        "",
        "| joint | in frame | PA in / out | visible | PA visible / occluded |",
        "|---|---|---|---|---|",
    ]
    for a in table.in_frame:
        lines.append(
            f"| {a['joint']} | {100 * a['in_frame']:.1f} % | {_f(a['pa_in_frame'])} / "
            f"{_f(a['pa_out_of_frame'])} | {100 * a['visible']:.1f} % | {_f(a['pa_visible'])} / "
            f"{_f(a['pa_occluded'])} |"
        )
    sp = table.speed
    lines += ["", f"speed: {sp['frames_per_second']:.1f} frames/s (network only, batches of {sp['batch']})"]
    return "\n".join(lines)
