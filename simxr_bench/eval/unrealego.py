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
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from simxr_data.errors import InputError

from ..checkpoint import TrainingCheckpoint, checkpoint_file, load_checkpoint
from ..policies.options import option
from ..policies.registry import MethodSpec
from ..policies.simxr.model import parameter_count
from ..policies.unrealego.config import METHOD, UnrealEgoConfig
from ..policies.unrealego.data import check_fits, global_joints
from ..policies.unrealego.model import UnrealEgoNet
from ..rollout.policy import PolicyEpisode
from ..sensors import SensorStream
from .method import MethodTable, episode_scores, score_episodes
from .run import EvalOptions, Evaluation, require_same_rig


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
    rows = [r.without_physics() for r in rows if r.label == "all" and r.scoring == "until fall"]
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
    require_same_rig(ckpt, stream.rig_name, dataset, where)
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


def table_markdown(table: MethodTable) -> str:
    """The table as markdown (the metrics that need physics, Succ and G-MPJPE, shown as "-")."""
    return table.to_markdown(row_columns=("joints",))


# ------------------------------------------------------------------ the command's entry
@dataclass(frozen=True)
class FrameEvalOptions(EvalOptions):
    """The options of a per-frame estimator's ``eval`` command (no simulation)."""

    dataset: Path | None = option(None, kind="path")  # noqa: RUF009
    """Dataset to evaluate on: a render (simxr-data render) or ADT shards (simxr-data adt-shards)."""
    headset_trajectory: Path | None = option(None, kind="path")  # noqa: RUF009
    """Refused: UnrealEgo estimates the pose from the images alone, and a headset trajectory has none."""
    device: str = option("cpu")
    """Torch device (cuda on a GPU)."""
    out: Path | None = option(None, kind="file")  # noqa: RUF009
    """Write the table as JSON (simxr-eval format, what simxr-bench report reads)."""
    batch: int = option(64, kind="int", low=1)
    """Frames per forward pass."""


def evaluate_per_frame(spec: MethodSpec, o: FrameEvalOptions, own, given: frozenset[str]) -> Evaluation:
    """``eval unrealego``: the checkpoint on every frame of a dataset's split."""
    if o.headset_trajectory is not None:
        raise InputError(
            o.headset_trajectory,
            "UnrealEgo estimates the pose from the images alone and a headset "
            "trajectory has none: evaluate it on a dataset (--dataset)",
        )
    if o.dataset is None:
        raise InputError(None, "give --dataset (the dataset to evaluate on)")
    table = evaluate_checkpoint(
        o.checkpoint, o.dataset, o.split, o.batch, o.threads, not o.quiet, o.device, o.feasible_only
    )
    return Evaluation(table_markdown(table), table)


evaluate_per_frame.options = FrameEvalOptions
