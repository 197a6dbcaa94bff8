"""Pretraining of the students' image encoder on a dataset's training split: regress the headset-frame joints.

The network (:class:`~simxr_bench.policies.encoder.model.PoseEncoderNet`) is a
student's siamese backbone and a linear head; its target is what UnrealEgo
predicts, the 24 ground-truth joints in the headset frame (m,
:func:`~simxr_bench.policies.unrealego.data.load_frames`), its loss their MPJPE
(mean over joints of the Euclidean error). The head's bias starts at the mean
pose of the fitting frames.

Nothing here reads the test split. The training split's sequences are divided,
seeded, into a fitting part and a **validation** part (``validation`` of them,
at least one); for each learning rate of ``lrs`` the network is trained from the
same initialisation with Adam, minibatches of ``batch`` frames in an order drawn
from :func:`simxr_data.randomness.rng_for`, for at most ``epochs`` epochs,
stopping once the validation MPJPE has not fallen for ``patience`` epochs. The
weights kept are those of the lowest validation MPJPE over every epoch and
learning rate: the epochs and the rate are chosen on the validation part. The
mean pose's validation MPJPE is reported beside it (what an encoder that sees
nothing gets).

The run folder holds ``checkpoint.pt`` (:mod:`simxr_bench.policies.encoder.file`,
readable with ``torch.load(weights_only=True)``), ``config.json`` and
``log.jsonl`` (one entry per epoch and learning rate, written as they end;
the checkpoint is written once, at the end, so a killed run starts over). The
same command again
with the same settings reports the finished encoder and trains nothing.
"""

from __future__ import annotations

import copy
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
import torch

from simxr_data.atomic import atomic_write_bytes
from simxr_data.errors import InputError
from simxr_data.randomness import rng_for
from simxr_data.skeleton import JOINT_NAMES

from ..checkpoint import TrainingCheckpoint, checkpoint_file, save_checkpoint
from ..policies.encoder.config import EncoderConfig
from ..policies.encoder.file import METHOD, PretrainedEncoder, load_encoder
from ..policies.encoder.model import PoseEncoderNet
from ..policies.unrealego.data import FrameSet, load_frames
from ..sensors import SensorStream


@dataclass(frozen=True)
class EncoderTrainConfig:
    """The optimisation and the validation split (module doc)."""

    epochs: int = 30  # at most, per learning rate
    patience: int = 5  # epochs without a lower validation MPJPE before stopping
    batch: int = 32
    lrs: tuple[float, ...] = (1e-3,)
    validation: float = 0.2  # share of the training split's sequences held out
    frame_stride: int = 1  # every k-th frame of each sequence
    threads: int = 1
    device: str = "cpu"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.patience < 1 or self.batch < 1 or self.frame_stride < 1:
            raise ValueError("epochs, patience, batch and frame_stride must be >= 1")
        if not self.lrs or min(self.lrs) <= 0:
            raise ValueError("at least one learning rate, each > 0, is needed")
        if not 0 < self.validation < 1:
            raise ValueError(f"validation is a share of the sequences in (0, 1), got {self.validation}")

    def to_dict(self) -> dict:
        return {**asdict(self), "lrs": list(self.lrs)}

    @classmethod
    def from_dict(cls, data: dict) -> EncoderTrainConfig:
        values = {f.name: data[f.name] for f in fields(cls) if f.name in data}
        return cls(**{**values, "lrs": tuple(values.get("lrs", cls.lrs))})


@dataclass(frozen=True)
class EncoderResult:
    """What the training ended with (MPJPE in mm)."""

    encoder: PretrainedEncoder
    validation_mpjpe_mm: float  # of the weights kept
    train_mpjpe_mm: float  # theirs, on the fitting frames
    mean_pose_mpjpe_mm: float  # the mean pose's, on the validation frames
    lr: float
    epoch: int  # of the weights kept (1-based)
    fit_sequences: int
    validation_sequences: int
    seconds: float
    trained: bool  # False: the run folder held it already
    validation_joints_mm: dict[str, float] = field(default_factory=dict)  # per joint, of the weights kept
    mean_pose_joints_mm: dict[str, float] = field(default_factory=dict)  # the mean pose's, per joint


def split_validation(sequences: list[str], share: float, seed: int) -> tuple[list[str], list[str]]:
    """(fitting, validation) sequences: a seeded ``share`` of ``sequences`` (at least one) held out."""
    if len(sequences) < 2:
        raise ValueError("needs at least 2 training sequences: one is held out for validation")
    order = rng_for(seed, "encoder", "validation").permutation(len(sequences))
    held = max(1, round(share * len(sequences)))
    chosen = set(order[:held].tolist())
    return [s for i, s in enumerate(sequences) if i not in chosen], [s for i, s in enumerate(sequences) if i in chosen]


def mpjpe(pred: torch.Tensor, joints: torch.Tensor) -> torch.Tensor:
    """Mean over batch and joints of the Euclidean joint error (m)."""
    return torch.linalg.vector_norm(pred - joints, dim=-1).mean()


@torch.no_grad()
def joint_errors(net: PoseEncoderNet, frames: FrameSet, device: torch.device, batch: int = 64) -> np.ndarray:
    """Each joint's mean Euclidean error [J] (m) of ``net`` over every frame of ``frames``."""
    net.eval()
    total = torch.zeros(frames.joints.shape[1], dtype=torch.float64)
    for start in range(0, len(frames), batch):
        images = torch.from_numpy(frames.images[start : start + batch]).to(device)
        joints = torch.from_numpy(frames.joints[start : start + batch]).to(device)
        total += torch.linalg.vector_norm(net(images) - joints, dim=-1).sum(0).double().cpu()
    return (total / len(frames)).numpy()


def evaluate_mpjpe(net: PoseEncoderNet, frames: FrameSet, device: torch.device, batch: int = 64) -> float:
    """MPJPE (m) of ``net`` on every frame of ``frames``."""
    return float(joint_errors(net, frames, device, batch).mean())


def per_joint_mm(errors: np.ndarray) -> dict[str, float]:
    """Per-joint errors (m) as {joint name: mm}, rounded to 0.1 mm."""
    return {name: round(1000 * float(e), 1) for name, e in zip(JOINT_NAMES, errors)}


def _epoch(
    net: PoseEncoderNet, opt: torch.optim.Optimizer, frames: FrameSet, cfg: EncoderTrainConfig, key: tuple
) -> float:
    """One pass over ``frames`` in a seeded order; the mean minibatch MPJPE (m)."""
    net.train()
    device = next(net.parameters()).device
    order = rng_for(cfg.seed, "encoder", *key).permutation(len(frames))
    losses = []
    for start in range(0, len(order), cfg.batch):
        idx = np.sort(order[start : start + cfg.batch])
        images = torch.from_numpy(frames.images[idx]).to(device)
        joints = torch.from_numpy(frames.joints[idx]).to(device)
        loss = mpjpe(net(images), joints)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return float(np.mean(losses))


def _write_log(out: Path, history: list[dict]) -> None:
    """``log.jsonl``: one line per epoch and learning rate so far (``selected`` marks the
    weights kept once training ends)."""
    atomic_write_bytes(out / "log.jsonl", "".join(json.dumps(h) + "\n" for h in history).encode())


def _identity(stream: SensorStream, net: EncoderConfig, cfg: EncoderTrainConfig) -> dict:
    keep = {k: v for k, v in cfg.to_dict().items() if k not in ("threads", "device")}
    return {"network": net.to_dict(), "train": keep, "dataset": stream.identity().get("config_hash")}


def train_encoder(
    stream: SensorStream,
    net_config: EncoderConfig,
    cfg: EncoderTrainConfig,
    out: str | Path,
    progress: Callable[[dict], None] | None = None,
) -> EncoderResult:
    """Train the encoder into the run folder ``out`` (module doc)."""
    out = Path(out)
    target = checkpoint_file(out)
    sequences = stream.require_split("train")
    try:
        fit_names, val_names = split_validation(sequences, cfg.validation, cfg.seed)
    except ValueError as exc:
        raise InputError(stream.root, str(exc)) from None
    if target.exists():
        return _finished(stream, net_config, cfg, target, fit_names, val_names)
    began = time.perf_counter()
    torch.set_num_threads(cfg.threads)
    device = torch.device(cfg.device)
    fit = load_frames(stream, fit_names, cfg.frame_stride)
    val = load_frames(stream, val_names, cfg.frame_stride)
    mean_pose = torch.from_numpy(fit.joints.mean(0))
    mean_pose_joints = torch.linalg.vector_norm(torch.from_numpy(val.joints) - mean_pose, dim=-1).mean(0).numpy()
    mean_pose_error = float(mean_pose_joints.mean())
    out.mkdir(parents=True, exist_ok=True)
    history: list[dict] = []
    best: tuple[float, dict, dict] | None = None  # (validation MPJPE, state, entry)
    for li, lr in enumerate(cfg.lrs):
        torch.manual_seed(cfg.seed)
        net = PoseEncoderNet(net_config)
        net.set_mean_pose(mean_pose)
        net.to(device)
        opt = torch.optim.Adam(net.parameters(), lr=lr)
        since_best, lr_best = 0, float("inf")
        for epoch in range(1, cfg.epochs + 1):
            train_loss = _epoch(net, opt, fit, cfg, (li, epoch))
            val_error = evaluate_mpjpe(net, val, device)
            entry = {
                "lr": lr,
                "epoch": epoch,
                "train_loss_mm": 1000 * train_loss,
                "validation_mpjpe_mm": 1000 * val_error,
                "selected": False,
            }
            history.append(entry)
            _write_log(out, history)
            if progress:
                progress(entry)
            if best is None or val_error < best[0]:
                best = (val_error, copy.deepcopy(net.state_dict()), entry)
            if val_error < lr_best:
                lr_best, since_best = val_error, 0
            else:
                since_best += 1
                if since_best >= cfg.patience:
                    break
    val_error, state, chosen = best
    chosen["selected"] = True
    net = PoseEncoderNet(net_config)
    net.load_state_dict(state)
    net.to(device)
    train_error = evaluate_mpjpe(net, fit, device)
    chosen["train_mpjpe_mm"] = 1000 * train_error
    train_config = {
        **cfg.to_dict(),
        "fit_sequences": fit_names,
        "validation_sequences": val_names,
        "mean_pose_validation_mpjpe_mm": 1000 * mean_pose_error,
        # per joint, what the latent holds of each (the wrists: what the cameras add to the headset)
        "validation_joint_mpjpe_mm": per_joint_mm(joint_errors(net, val, device)),
        "mean_pose_validation_joint_mpjpe_mm": per_joint_mm(mean_pose_joints),
        "loss": "MPJPE of the 24 headset-frame joints (m)",
    }
    ckpt = TrainingCheckpoint(
        method=METHOD,
        config=net_config.to_dict(),
        model={k: v.detach().cpu() for k, v in state.items()},
        train_config=train_config,
        dataset=stream.identity(),
        rig=stream.rig_name,
        epoch=int(chosen["epoch"]),
        samples=int(sum(len(fit) for h in history)),
        history=history,
    )
    atomic_write_bytes(out / "config.json", json.dumps(_identity(stream, net_config, cfg), indent=1).encode())
    _write_log(out, history)
    save_checkpoint(out, ckpt)
    return EncoderResult(
        load_encoder(target),
        1000 * val_error,
        1000 * train_error,
        1000 * mean_pose_error,
        float(chosen["lr"]),
        int(chosen["epoch"]),
        len(fit_names),
        len(val_names),
        time.perf_counter() - began,
        True,
        train_config["validation_joint_mpjpe_mm"],
        train_config["mean_pose_validation_joint_mpjpe_mm"],
    )


def _finished(
    stream: SensorStream,
    net_config: EncoderConfig,
    cfg: EncoderTrainConfig,
    target: Path,
    fit_names: list[str],
    val_names: list[str],
) -> EncoderResult:
    """The encoder a run folder holds already, if it was trained with these settings on this dataset."""
    encoder = load_encoder(target)
    theirs = EncoderTrainConfig.from_dict(encoder.train_config)
    ours, mine = (theirs.to_dict(), cfg.to_dict())
    for key in ("threads", "device"):
        ours.pop(key), mine.pop(key)
    if encoder.config != net_config or ours != mine:
        raise InputError(target, "holds an encoder trained with other settings; use another --out or the same options")
    if encoder.dataset.get("config_hash") != stream.identity().get("config_hash"):
        raise InputError(target, "holds an encoder of another dataset; use another --out")
    chosen = encoder.selected()
    return EncoderResult(
        encoder,
        float(chosen.get("validation_mpjpe_mm", float("nan"))),
        float(chosen.get("train_mpjpe_mm", float("nan"))),
        float(encoder.train_config.get("mean_pose_validation_mpjpe_mm", float("nan"))),
        float(chosen.get("lr", float("nan"))),
        int(chosen.get("epoch", 0)),
        len(fit_names),
        len(val_names),
        0.0,
        False,
        dict(encoder.train_config.get("validation_joint_mpjpe_mm", {})),
        dict(encoder.train_config.get("mean_pose_validation_joint_mpjpe_mm", {})),
    )
