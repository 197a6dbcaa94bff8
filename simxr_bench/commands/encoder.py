"""``simxr-bench train encoder``: a thin shell over :func:`simxr_bench.train.encoder.train_encoder`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import click
from tqdm import tqdm

from ..policies.backbones import backbone_features
from ..policies.encoder.config import EncoderConfig
from ..policies.options import option
from ..sensors import SensorStream
from ..train.encoder import EncoderTrainConfig, train_encoder
from .options import click_options, from_options


@dataclass(frozen=True)
class EncoderOptions:
    """``train encoder``'s options."""

    dataset: Path = option(kind="path", required=True)  # noqa: RUF009
    """Rendered dataset (simxr-data render); its train split is used (a part of it for validation)."""
    out: Path = option(kind="dir", required=True)  # noqa: RUF009
    """Run folder: checkpoint.pt (the encoder, for --encoder of train simxr / kinpoly-v), config.json, log.jsonl."""
    backbone: str = option("small", kind="choice", choices=("small", "keypoints", "resnet18"))
    """The students' backbone: small (a narrow CNN for CPU work), keypoints (the same convolutions
    ending in a spatial softmax: where each feature lies in the image, not only what it is) or
    resnet18 (the paper's)."""
    norm: str = option("group", kind="choice", choices=("group", "batch"))
    """Backbone normalisation, as the students' --norm."""
    epochs: int = option(30, kind="int", low=1)
    """At most this many epochs per learning rate (passes over the fitting frames)."""
    patience: int = option(5, kind="int", low=1)
    """Stop a learning rate after this many epochs without a lower validation MPJPE."""
    lrs: tuple[float, ...] = option(kind="float", low=0.0, low_open=True, names=("--lr",), multiple=True)
    """Adam learning rate; give it several times to choose among them on validation [1e-3]."""
    batch: int = option(32, kind="int", low=1)
    """Frames per Adam step."""
    validation: float = option(0.2, kind="float", low=0.0, high=1.0, low_open=True, high_open=True)
    """Share of the training sequences held out for validation (at least one)."""
    frame_stride: int = option(1, kind="int", low=1)
    """Train on every k-th frame of each sequence (the frames are held in memory: N x views x h x w bytes)."""
    threads: int = option(1, kind="int", low=1)
    """Torch threads."""
    device: str = option("cpu")
    """Torch device (cuda on a GPU)."""
    seed: int = option(0, kind="int", low=0)
    """Seed of every random draw."""
    quiet: bool = option(kind="flag")
    """No progress bar."""


def _train_encoder(**values) -> None:
    """Pretrain the students' image encoder: regress the 24 headset-frame joints (what
    UnrealEgo predicts) from the training split's images, with the students' backbone and a
    linear head.

    Epochs and learning rate are chosen on a validation part of the training split (the
    test split is never read); the weights of the lowest validation MPJPE are kept. Give the
    run folder to train simxr / kinpoly-v --encoder to train a student over it, frozen.

    \b
    Examples:
      simxr-bench train encoder --dataset data/quest2 --out runs/encoder
      simxr-bench train encoder --dataset data/quest2 --out runs/encoder --lr 3e-3 --lr 1e-3 --lr 3e-4
    """
    o = from_options(EncoderOptions, values)
    stream = SensorStream(o.dataset)
    views, h, w = stream.image_shape
    net = EncoderConfig(views=views, image_size=(h, w), backbone=o.backbone, norm=o.norm)
    cfg = EncoderTrainConfig(
        epochs=o.epochs,
        patience=o.patience,
        batch=o.batch,
        lrs=tuple(o.lrs) or EncoderTrainConfig.lrs,
        validation=o.validation,
        frame_stride=o.frame_stride,
        threads=o.threads,
        device=o.device,
        seed=o.seed,
    )
    bar = tqdm(desc="encoder", unit="epoch", disable=o.quiet)

    def show(entry: dict) -> None:
        bar.set_postfix(lr=f"{entry['lr']:g}", val_mm=f"{entry['validation_mpjpe_mm']:.1f}")
        bar.update()

    result = train_encoder(stream, net, cfg, o.out, show)
    bar.close()
    done = "trained" if result.trained else "already trained"
    click.echo(
        f"{result.encoder.path}: {done}; {o.backbone} backbone, {views} views of {w}x{h}, latent "
        f"{views * backbone_features(o.backbone)}; validation MPJPE {result.validation_mpjpe_mm:.1f} mm "
        f"(the mean pose: {result.mean_pose_mpjpe_mm:.1f} mm){_wrists(result)} at epoch {result.epoch}, lr {result.lr:g}; "
        f"fitting MPJPE {result.train_mpjpe_mm:.1f} mm; {result.fit_sequences} fitting and "
        f"{result.validation_sequences} validation sequences of the training split; SHA-256 {result.encoder.sha256}"
    )


def _wrists(result) -> str:
    """ ", wrists L / R a / b mm (the mean pose: c / d)" where the result has per-joint errors."""
    ours, mean = result.validation_joints_mm, result.mean_pose_joints_mm
    if "L_Wrist" not in ours or "L_Wrist" not in mean:
        return ""
    return (
        f", wrists L / R {ours['L_Wrist']:.1f} / {ours['R_Wrist']:.1f} mm "
        f"(the mean pose: {mean['L_Wrist']:.1f} / {mean['R_Wrist']:.1f})"
    )


train_encoder_command = click.Command(
    "encoder", callback=_train_encoder, params=click_options(EncoderOptions), help=_train_encoder.__doc__
)
