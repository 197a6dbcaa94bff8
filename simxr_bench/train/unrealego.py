"""Training of UnrealEgo in two stages on a rendered dataset's training frames (no simulation).

1. **heatmaps**: :class:`~simxr_bench.policies.unrealego.model.HeatmapNet` learns
   a Gaussian per view and joint at the shards' joint projections
   (:mod:`~simxr_bench.policies.unrealego.heatmaps`); loss: mean squared error
   over every view, joint and heatmap pixel (UnrealEgo's λ_heatmap = 1).
2. **pose**, stage 1 frozen (eval mode, no gradients): the
   :class:`~simxr_bench.policies.unrealego.model.PoseAutoEncoder` takes stage 1's
   heatmaps; loss (UnrealEgo's weights and units) =
   ``0.1 x MPJPE (cm) - 0.001 x sum over bones of cos(predicted, true bone direction)
   + 0.001 x MSE(reconstructed heatmaps, stage 1's heatmaps)``, on all 24 joints in
   the headset frame, batch means.

Both stages: Adam, lr 1e-3, minibatches of 16 frames, each epoch one pass over
the frames in an order drawn from :func:`simxr_data.randomness.rng_for`
(seed, stage, epoch); with ``lr_decay`` the lr stays for the first half of a
stage's epochs and falls linearly over the second (UnrealEgo's ``niter`` +
``niter_decay``). The stage-2 pose head's offset (``mean_pose``) is the mean
headset-frame pose of the training frames.

With ``patience`` > 0 a validation part of the training split (``validation``
of its sequences, drawn with the seed; never the test split) is held out, the
stage's loss on it is measured after every epoch, and a stage ends early once
it has not fallen for ``patience`` epochs: the run trains until its validation
loss stops falling, its epochs only an upper bound. The log records the
validation loss and the cost (steps, frames, seconds) of every epoch.

The run folder holds ``checkpoint.pt`` (:mod:`simxr_bench.checkpoint`, written
atomically every ``checkpoint_every`` steps, at each epoch's end and when
stopped), ``config.json``, ``log.jsonl`` (one entry per epoch) and
``curve.png``. A checkpoint holds the stage, epoch and step within it; a run
started again with the same settings goes on from there and ends with the same
weights as one never stopped (same machine, same thread count).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from simxr_data.atomic import atomic_path
from simxr_data.errors import InputError
from simxr_data.randomness import rng_for
from simxr_data.skeleton import JOINT_NAMES, PARENTS

from ..checkpoint import TrainingCheckpoint, checkpoint_file, load_checkpoint
from ..policies.registry import MethodSpec
from ..policies.simxr.model import parameter_count
from ..policies.unrealego.config import HEAD_NECK, METHOD, UnrealEgoConfig
from ..policies.unrealego.data import FrameSet, check_fits, load_frames
from ..policies.unrealego.heatmaps import gaussian_targets, seen_joints
from ..policies.unrealego.model import UnrealEgoNet
from ..sensors import SensorStream
from .run import RunOptions, TrainJob, save_run, write_run_config

STAGES = ("heatmap", "pose")
JOINT_RULES = ("seen", "no-head-neck")
FREE_ON_RESUME = ("heatmap_epochs", "pose_epochs", "checkpoint_every", "threads", "device")
_CHILDREN = list(range(1, len(PARENTS)))
_PARENTS = [PARENTS[j] for j in _CHILDREN]


@dataclass(frozen=True)
class UnrealEgoTrainConfig:
    """The two stages' optimisation (module doc; UnrealEgo's code: 5 + 5 epochs per stage,
    batch 16, Adam 1e-3)."""

    heatmap_epochs: int = 10
    pose_epochs: int = 10
    batch: int = 16
    lr: float = 1e-3
    lr_decay: bool = True
    mpjpe_weight: float = 0.1  # x MPJPE in cm
    cosine_weight: float = 0.001  # x sum of bone cosines (subtracted)
    reconstruction_weight: float = 0.001  # x heatmap MSE
    frame_stride: int = 1  # every k-th training frame
    checkpoint_every: int = 500  # steps
    threads: int = 1
    device: str = "cpu"
    seed: int = 0
    feasible_only: bool = False  # train on the sequences a flat floor allows (SensorStream.feasibility)
    patience: int = 0  # epochs without a lower validation loss before a stage ends (0: no validation)
    validation: float = 0.1  # share of the training sequences held out for validation (with patience)

    def __post_init__(self) -> None:
        if not 0.0 < self.validation < 1.0 or self.patience < 0:
            raise ValueError("validation must lie in (0, 1) and patience be >= 0")
        if self.batch < 2 or self.frame_stride < 1 or self.checkpoint_every < 1:
            raise ValueError("batch >= 2 (batch norm), frame_stride >= 1 and checkpoint_every >= 1 are needed")
        if self.heatmap_epochs < 0 or self.pose_epochs < 0:
            raise ValueError("epochs must be >= 0")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> UnrealEgoTrainConfig:
        return cls(**{f.name: data[f.name] for f in fields(cls) if f.name in data})


# ------------------------------------------------------------------ losses
def validation_sequences(train: list[str], config: UnrealEgoTrainConfig) -> list[str]:
    """The training sequences held out for validation: ``config.validation`` of them (at
    least one, and one fewer than all), drawn with the run's seed."""
    count = min(max(1, round(config.validation * len(train))), len(train) - 1)
    order = rng_for(config.seed, METHOD, "validation").permutation(len(train))
    return sorted(train[i] for i in order[:count])


def heatmap_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Stage 1: mean squared error over every view, joint and pixel."""
    return F.mse_loss(pred, target)


def bone_cosines(pred: torch.Tensor, gt: torch.Tensor) -> torch.Tensor:
    """[B]: sum over the skeleton's 23 bones of cos(predicted bone, true bone), joints [B, 24, 3]."""
    bp = pred[:, _CHILDREN] - pred[:, _PARENTS]
    bg = gt[:, _CHILDREN] - gt[:, _PARENTS]
    return F.cosine_similarity(bp, bg, dim=-1, eps=1e-8).sum(-1)


@dataclass(frozen=True)
class PoseLoss:
    """Stage 2's loss and its parts (scalar tensors): MPJPE in cm, the bone-cosine sum,
    the heatmap reconstruction MSE."""

    total: torch.Tensor
    mpjpe_cm: torch.Tensor
    cosine: torch.Tensor
    reconstruction: torch.Tensor


def pose_loss(
    pred: torch.Tensor, gt: torch.Tensor, rec: torch.Tensor, heatmaps: torch.Tensor, cfg: UnrealEgoTrainConfig
) -> PoseLoss:
    """Stage 2 (module doc): joints [B, 24, 3] in m, heatmaps [B, V, J, H, W]."""
    mpjpe = torch.linalg.norm(pred - gt, dim=-1).mean() * 100.0
    cosine = bone_cosines(pred, gt).mean()
    recon = F.mse_loss(rec, heatmaps.detach())
    total = cfg.mpjpe_weight * mpjpe - cfg.cosine_weight * cosine + cfg.reconstruction_weight * recon
    return PoseLoss(total, mpjpe, cosine, recon)


def lr_factor(epoch: int, epochs: int, decay: bool = True) -> float:
    """The lr multiplier of ``epoch`` (0-based) of a stage of ``epochs``: 1 for the first
    half, then a linear fall (the last epoch at 1 / (decay epochs + 1))."""
    if not decay or epochs < 2:
        return 1.0
    keep = math.ceil(epochs / 2)
    return 1.0 - max(0, epoch + 1 - keep) / (epochs - keep + 1)


# ------------------------------------------------------------------ setup helpers
def choose_heatmap_joints(rule: str, frames: FrameSet) -> tuple[int, ...]:
    """``seen``: the joints in frame somewhere in the training frames; ``no-head-neck``:
    all but Neck and Head (SimXR's rule)."""
    if rule == "seen":
        joints = seen_joints(frames.in_frame)
        if not joints:
            raise InputError(None, "no joint is in frame in any training image: nothing for stage 1 to learn")
        return joints
    if rule == "no-head-neck":
        return tuple(j for j in range(len(JOINT_NAMES)) if j not in HEAD_NECK)
    raise ValueError(f"unknown heatmap joint rule {rule!r}; choose one of {JOINT_RULES}")


class UnrealEgoTrainer:
    """Trains both stages into a run folder (module doc). ``frames``: the training frames
    if already loaded (:func:`load_frames` of the train split at ``frame_stride``)."""

    def __init__(
        self,
        stream: SensorStream,
        network: UnrealEgoConfig,
        config: UnrealEgoTrainConfig,
        run_dir: str | Path,
        frames: FrameSet | None = None,
    ):
        self.stream, self.network, self.config = stream, network, config
        self.run_dir = Path(run_dir)
        self.train_seqs = stream.require_split("train", config.feasible_only)
        check_fits(network, stream, stream.root)
        self.validation_seqs = validation_sequences(self.train_seqs, config) if config.patience else []
        fit = [s for s in self.train_seqs if s not in set(self.validation_seqs)]
        self.frames = frames if frames is not None else load_frames(stream, fit, config.frame_stride)
        self.val_frames = (
            load_frames(stream, self.validation_seqs, config.frame_stride) if self.validation_seqs else None
        )
        self.best_val, self.stalled_epochs = float("inf"), 0
        if len(self.frames) < 2:
            raise InputError(stream.root, "fewer than 2 training frames (batch norm needs 2)")
        torch.manual_seed(config.seed)
        torch.set_num_threads(config.threads)
        self.device = torch.device(config.device)
        self.model = UnrealEgoNet(network).to(self.device)
        self.stage, self.stage_epoch, self.step_in_epoch = 0, 0, 0  # stage 0: heatmaps, 1: pose
        self.heatmap_epochs_done = 0
        self.steps, self.samples, self.history = 0, 0, []
        self.running: dict[str, float] = {}
        self.opt = self._optimizer()
        if checkpoint_file(self.run_dir).exists():
            self._resume(load_checkpoint(self.run_dir, METHOD))
        self.set_stage()

    # ------------------------------------------------------------ state
    @property
    def batch(self) -> int:
        return min(self.config.batch, len(self.frames))

    @property
    def steps_per_epoch(self) -> int:
        return len(self.frames) // self.batch

    def _optimizer(self) -> torch.optim.Adam:
        part = self.model.heatmap if self.stage == 0 else self.model.autoencoder
        return torch.optim.Adam(part.parameters(), lr=self.config.lr)

    def _position(self) -> dict:
        return {
            "stage": self.stage,
            "stage_epoch": self.stage_epoch,
            "step_in_epoch": self.step_in_epoch,
            "heatmap_epochs_done": self.heatmap_epochs_done,
            "steps": self.steps,
            "running": self.running,
            "best_val": self.best_val,
            "stalled_epochs": self.stalled_epochs,
        }

    def _train_config(self) -> dict:
        return {**self.config.to_dict(), "objective": "two-stage supervised"}

    def _resume(self, ckpt: TrainingCheckpoint) -> None:
        path = checkpoint_file(self.run_dir)
        mine, theirs = self._train_config(), dict(ckpt.train_config)
        theirs.setdefault("feasible_only", False)  # runs saved before this field
        for key in FREE_ON_RESUME:
            mine.pop(key), theirs.pop(key, None)
        if ckpt.config != self.network.to_dict() or theirs != mine:
            raise InputError(path, "holds a run with other settings; use another --out or the same options")
        if ckpt.dataset.get("config_hash") != self.stream.identity().get("config_hash"):
            raise InputError(path, "was trained on another dataset; use another --out")
        pos = ckpt.sampler
        # with patience the epochs are upper bounds: stage 1 may have ended early by design
        if pos["stage"] == 1 and not self.config.patience and self.config.heatmap_epochs > pos["heatmap_epochs_done"]:
            raise InputError(
                path,
                f"stage 1 ended after {pos['heatmap_epochs_done']} epochs and stage 2 has begun: "
                f"--heatmap-epochs {self.config.heatmap_epochs} cannot be reached any more",
            )
        self.model.load_state_dict(ckpt.model)
        self.stage, self.stage_epoch, self.step_in_epoch = pos["stage"], pos["stage_epoch"], pos["step_in_epoch"]
        self.heatmap_epochs_done, self.steps, self.running = (
            pos["heatmap_epochs_done"],
            pos["steps"],
            dict(pos["running"]),
        )
        self.best_val, self.stalled_epochs = float(pos.get("best_val", float("inf"))), int(pos.get("stalled_epochs", 0))
        self.samples, self.history = ckpt.samples, list(ckpt.history)
        self.set_stage()
        self.opt = self._optimizer()
        if ckpt.optimizer:
            self.opt.load_state_dict(ckpt.optimizer)

    def checkpoint(self) -> TrainingCheckpoint:
        return TrainingCheckpoint(
            method=METHOD,
            config=self.network.to_dict(),
            model=self.model.state_dict(),
            train_config=self._train_config(),
            optimizer=self.opt.state_dict(),
            rng=torch.get_rng_state(),
            sampler=self._position(),
            dataset=self.stream.identity(),
            rig=self.stream.rig_name,
            epoch=len(self.history),
            samples=self.samples,
            history=self.history,
        )

    def save(self) -> None:
        save_run(self.run_dir, self.checkpoint(), self.history)
        plot_curves(self.history, self.run_dir / "curve.png")

    def set_stage(self) -> None:
        """Train mode and gradients for the current stage; stage 1 frozen in stage 2."""
        frozen = self.stage == 1
        self.model.heatmap.train(not frozen)
        self.model.heatmap.requires_grad_(not frozen)
        self.model.autoencoder.train(frozen)

    def begin_pose_stage(self) -> None:
        self.stage, self.stage_epoch, self.step_in_epoch, self.running = 1, 0, 0, {}
        self.best_val, self.stalled_epochs = float("inf"), 0
        with torch.no_grad():
            self.model.autoencoder.mean_pose.copy_(torch.from_numpy(self.frames.joints.mean(axis=0)))
        self.set_stage()
        self.opt = self._optimizer()

    # ------------------------------------------------------------ steps
    def batch_indices(self, stage: int, epoch: int, step: int) -> np.ndarray:
        """Frame indices of minibatch ``step`` of ``epoch`` (0-based) of ``stage``."""
        order = rng_for(self.config.seed, METHOD, STAGES[stage], epoch).permutation(len(self.frames))
        return np.sort(order[step * self.batch : (step + 1) * self.batch])

    def tensors(self, idx: np.ndarray, frames: FrameSet | None = None) -> dict[str, torch.Tensor]:
        """Images (uint8), heatmap targets and headset-frame joints of frames ``idx`` (of the
        training frames, or of ``frames``)."""
        f, j = frames if frames is not None else self.frames, list(self.network.heatmap_joints)
        uv = torch.from_numpy(f.uv[idx][:, :, j])
        in_frame = torch.from_numpy(f.in_frame[idx][:, :, j])
        targets = gaussian_targets(uv, in_frame, self.network.heatmap_size, self.network.sigma)
        return {
            "images": torch.from_numpy(f.images[idx]).to(self.device),
            "targets": targets.to(self.device),
            "joints": torch.from_numpy(f.joints[idx]).to(self.device),
        }

    def heatmap_step(self, batch: dict[str, torch.Tensor]) -> dict[str, float]:
        loss = heatmap_loss(self.model.heatmap(batch["images"]), batch["targets"])
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()
        return {"loss": float(loss.detach())}

    def pose_step(self, batch: dict[str, torch.Tensor]) -> dict[str, float]:
        with torch.no_grad():
            heatmaps = self.model.heatmap(batch["images"])
        joints, rec = self.model.autoencoder(heatmaps)
        loss = pose_loss(joints, batch["joints"], rec, heatmaps, self.config)
        self.opt.zero_grad(set_to_none=True)
        loss.total.backward()
        self.opt.step()
        return {
            "loss": float(loss.total.detach()),
            "mpjpe_mm": 10.0 * float(loss.mpjpe_cm.detach()),
            "cosine": float(loss.cosine.detach()),
            "reconstruction": float(loss.reconstruction.detach()),
        }

    @torch.no_grad()
    def validation_loss(self) -> float:
        """The current stage's loss on the validation frames (eval mode), frame-weighted."""
        self.model.eval()
        total, count = 0.0, 0
        for start in range(0, len(self.val_frames), self.batch):
            idx = np.arange(start, min(start + self.batch, len(self.val_frames)))
            batch = self.tensors(idx, self.val_frames)
            heatmaps = self.model.heatmap(batch["images"])
            if self.stage == 0:
                loss = heatmap_loss(heatmaps, batch["targets"])
            else:
                joints, rec = self.model.autoencoder(heatmaps)
                loss = pose_loss(joints, batch["joints"], rec, heatmaps, self.config).total
            total, count = total + float(loss) * idx.size, count + idx.size
        self.set_stage()
        return total / count

    def stalled(self) -> bool:
        """The current stage's validation loss has not fallen for ``patience`` epochs."""
        return self.config.patience > 0 and self.stalled_epochs >= self.config.patience

    def _stage_epochs(self) -> int:
        return self.config.heatmap_epochs if self.stage == 0 else self.config.pose_epochs

    def _end_epoch(self) -> dict:
        n = max(self.running.pop("steps", 1.0), 1.0)
        seconds = self.running.pop("seconds", 0.0)
        parts = {k: v / n for k, v in self.running.items()}
        self.stage_epoch += 1
        if self.stage == 0:
            self.heatmap_epochs_done = self.stage_epoch
        log = {
            "stage": STAGES[self.stage],
            "epoch": self.stage_epoch,
            "steps": self.steps,
            "samples": self.samples,
            **parts,
            "lr": self.opt.param_groups[0]["lr"],
            "seconds": seconds,
            "frames_per_second": n * self.batch / seconds if seconds > 0 else float("nan"),
        }
        if self.val_frames is not None:
            log["val_loss"] = self.validation_loss()
            improved = log["val_loss"] < self.best_val
            self.best_val = min(self.best_val, log["val_loss"])
            self.stalled_epochs = 0 if improved else self.stalled_epochs + 1
        self.history.append(log)
        self.step_in_epoch, self.running = 0, {}
        return log

    def done(self) -> bool:
        return self.stage == 1 and (self.stage_epoch >= self.config.pose_epochs or self.stalled())

    def train(
        self,
        progress: Callable[[dict], None] | None = None,
        max_seconds: float | None = None,
        max_steps: int | None = None,
    ) -> TrainingCheckpoint:
        """Run both stages to their epochs (resuming where the run folder's checkpoint
        ended); stop early, with a checkpoint, after ``max_seconds`` of wall time or
        ``max_steps`` steps in this call. ``progress`` gets a dict after every step
        (``stage``, ``loss``, ``steps``; ``epoch_end`` with the epoch's log)."""
        cfg = self.config
        began, taken = time.perf_counter(), 0
        self.run_dir.mkdir(parents=True, exist_ok=True)
        run_config = {
            "method": METHOD,
            "network": self.network.to_dict(),
            "train": cfg.to_dict(),
            "heatmap_joint_names": [JOINT_NAMES[j] for j in self.network.heatmap_joints],
            "training_frames": len(self.frames),
            "dataset": self.stream.identity(),
        }
        write_run_config(self.run_dir, run_config)
        dirty = False
        while True:
            if self.stage == 0 and (self.stage_epoch >= cfg.heatmap_epochs or self.stalled()):
                self.heatmap_epochs_done = self.stage_epoch
                self.begin_pose_stage()
            if self.done():
                break
            for group in self.opt.param_groups:
                group["lr"] = cfg.lr * lr_factor(self.stage_epoch, self._stage_epochs(), cfg.lr_decay)
            start = time.perf_counter()
            batch = self.tensors(self.batch_indices(self.stage, self.stage_epoch, self.step_in_epoch))
            values = (self.heatmap_step if self.stage == 0 else self.pose_step)(batch)
            self.steps, self.samples, self.step_in_epoch, taken = (
                self.steps + 1,
                self.samples + self.batch,
                self.step_in_epoch + 1,
                taken + 1,
            )
            for k, v in {**values, "steps": 1.0, "seconds": time.perf_counter() - start}.items():
                self.running[k] = self.running.get(k, 0.0) + v
            info = {"stage": STAGES[self.stage], "steps": self.steps, **values}
            dirty = True
            if self.step_in_epoch >= self.steps_per_epoch:
                info["epoch_end"] = self._end_epoch()
                self.save()
                dirty = False
            elif self.steps % cfg.checkpoint_every == 0:
                self.save()
                dirty = False
            if progress:
                progress(info)
            if (max_steps is not None and taken >= max_steps) or (
                max_seconds is not None and time.perf_counter() - began > max_seconds
            ):
                break
        if dirty or not checkpoint_file(self.run_dir).exists():
            self.save()
        return self.checkpoint()

    @property
    def total_steps(self) -> int:
        return (self.config.heatmap_epochs + self.config.pose_epochs) * self.steps_per_epoch


def plot_curves(history: list[dict], out: str | Path) -> None:
    """``curve.png``: stage 1's heatmap MSE and stage 2's loss and training MPJPE per epoch."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not history:
        return
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    hm = [h for h in history if h["stage"] == "heatmap"]
    pose = [h for h in history if h["stage"] == "pose"]
    axes[0].plot([h["samples"] for h in hm], [h["loss"] for h in hm], "o-")
    axes[0].set(xlabel="samples", ylabel="heatmap MSE", title="stage 1: heatmaps")
    axes[1].plot([h["samples"] for h in pose], [h.get("mpjpe_mm") for h in pose], "o-")
    axes[1].set(xlabel="samples", ylabel="MPJPE (mm), training batches", title="stage 2: 3D pose, headset frame")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    with atomic_path(Path(out)) as tmp:
        fig.savefig(tmp, format="png", dpi=90)
    plt.close(fig)


# ------------------------------------------------------------------ the command's entry
def train_unrealego(spec: MethodSpec, shared: RunOptions, own, given: frozenset[str]) -> TrainJob:
    """``train unrealego``'s run: the training frames (without a validation part), the
    network sized for them, the trainer, and what the progress bar shows. ``own``: the
    spec's options (:class:`~simxr_bench.policies.unrealego.spec.UnrealEgoTrainOptions`)."""
    stream = SensorStream(shared.dataset)
    train_seqs = stream.require_split("train", shared.feasible_only)
    cfg = UnrealEgoTrainConfig(
        heatmap_epochs=own.heatmap_epochs,
        pose_epochs=own.pose_epochs,
        batch=own.batch,
        lr=own.lr,
        lr_decay=not own.no_lr_decay,
        frame_stride=own.frame_stride,
        checkpoint_every=own.checkpoint_every,
        threads=shared.threads,
        device=shared.device,
        seed=shared.seed,
        feasible_only=shared.feasible_only,
        patience=own.patience,
        validation=own.validation,
    )
    held_out = set(validation_sequences(train_seqs, cfg)) if own.patience else set()
    frames = load_frames(stream, [s for s in train_seqs if s not in held_out], own.frame_stride)
    views, h, w = frames.images.shape[1:]
    network = UnrealEgoConfig(
        views=views,
        image_size=(h, w),
        backbone=own.backbone,
        backbone_norm=own.norm,
        heatmap_joints=choose_heatmap_joints(own.heatmap_joints, frames),
        sigma=own.sigma,
    )
    trainer = UnrealEgoTrainer(stream, network, cfg, shared.out, frames)
    count, mb = parameter_count(trainer.model)
    dropped = [JOINT_NAMES[j] for j in range(len(JOINT_NAMES)) if j not in network.heatmap_joints]
    banner = (
        f"UnrealEgo: {count:,} parameters, {mb:.1f} MB (paper: 554.5 MB); backbone {own.backbone}, {views} views "
        f"of {w}x{h} padded to {network.padded_size[1]}x{network.padded_size[0]}, heatmaps "
        f"{network.heatmap_size[1]}x{network.heatmap_size[0]} for {network.num_heatmaps} joints (none for: "
        f"{', '.join(dropped) or '-'}); {len(frames)} training frames; starting at step {trainer.steps}"
    )
    return TrainJob(
        banner=banner,
        trainer=trainer,
        desc="unrealego",
        unit="step",
        total=trainer.total_steps,
        initial=min(trainer.steps, trainer.total_steps),
        postfix=_postfix,
        summary=lambda ckpt: _summary(trainer, ckpt, shared.out),
    )


train_unrealego.options = RunOptions


def _postfix(info: dict) -> dict[str, str]:
    extra = {"mpjpe_mm": f"{info['mpjpe_mm']:.0f}"} if "mpjpe_mm" in info else {}
    return {"stage": info["stage"], "loss": f"{info['loss']:.4f}", **extra}


def _summary(trainer: UnrealEgoTrainer, ckpt: TrainingCheckpoint, out: Path) -> str:
    last = {h["stage"]: h for h in ckpt.history}
    parts = [
        f"heatmap MSE {last['heatmap']['loss']:.5f}" if "heatmap" in last else "",
        f"training MPJPE {last['pose']['mpjpe_mm']:.1f} mm" if "pose" in last else "",
    ]
    if trainer.val_frames is not None:
        vals = [h["val_loss"] for h in ckpt.history if "val_loss" in h]
        parts.append(f"last validation loss {vals[-1]:.5f} ({len(trainer.val_frames)} held-out frames)" if vals else "")
    parts.append(f"cost {trainer.steps:,} steps, {trainer.samples:,} frames, {ckpt.train_seconds / 60:.1f} min")
    state = "done" if trainer.done() else "stopped (re-run to go on)"
    return f"{out}: {state} at step {trainer.steps}; " + "; ".join(p for p in parts if p)
