"""``simxr-bench train encoder``: a thin shell over :func:`simxr_bench.train.encoder.train_encoder`."""

from __future__ import annotations

from pathlib import Path

import click
from tqdm import tqdm

from ..policies.backbones import ResNet18, SmallCNN
from ..policies.encoder.config import EncoderConfig
from ..sensors import SensorStream
from ..train.encoder import EncoderTrainConfig, train_encoder


@click.command("encoder")
@click.option(
    "--dataset",
    required=True,
    type=click.Path(path_type=Path),
    help="Rendered dataset (simxr-data render); its train split is used (a part of it for validation).",
)
@click.option(
    "--out",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Run folder: checkpoint.pt (the encoder, for --encoder of train simxr / kinpoly-v), config.json, log.jsonl.",
)
@click.option(
    "--backbone",
    type=click.Choice(["small", "resnet18"]),
    default="small",
    show_default=True,
    help="The students' backbone: small (a narrow CNN for CPU work) or resnet18 (the paper's).",
)
@click.option(
    "--norm",
    type=click.Choice(["group", "batch"]),
    default="group",
    show_default=True,
    help="Backbone normalisation, as the students' --norm.",
)
@click.option(
    "--epochs",
    default=30,
    show_default=True,
    type=click.IntRange(1),
    help="At most this many epochs per learning rate (passes over the fitting frames).",
)
@click.option(
    "--patience",
    default=5,
    show_default=True,
    type=click.IntRange(1),
    help="Stop a learning rate after this many epochs without a lower validation MPJPE.",
)
@click.option(
    "--lr",
    "lrs",
    multiple=True,
    type=click.FloatRange(0.0, min_open=True),
    help="Adam learning rate; give it several times to choose among them on validation [1e-3].",
)
@click.option("--batch", default=32, show_default=True, type=click.IntRange(1), help="Frames per Adam step.")
@click.option(
    "--validation",
    default=0.2,
    show_default=True,
    type=click.FloatRange(0.0, 1.0, min_open=True, max_open=True),
    help="Share of the training sequences held out for validation (at least one).",
)
@click.option(
    "--frame-stride",
    default=1,
    show_default=True,
    type=click.IntRange(1),
    help="Train on every k-th frame of each sequence (the frames are held in memory: N x views x h x w bytes).",
)
@click.option("--threads", default=1, show_default=True, type=click.IntRange(1), help="Torch threads.")
@click.option("--device", default="cpu", show_default=True, help="Torch device (cuda on a GPU).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(0), help="Seed of every random draw.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def train_encoder_command(
    dataset, out, backbone, norm, epochs, patience, lrs, batch, validation, frame_stride, threads, device, seed, quiet
) -> None:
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
    stream = SensorStream(dataset)
    views, h, w = stream.image_shape
    net = EncoderConfig(views=views, image_size=(h, w), backbone=backbone, norm=norm)
    cfg = EncoderTrainConfig(
        epochs=epochs,
        patience=patience,
        batch=batch,
        lrs=tuple(lrs) or EncoderTrainConfig.lrs,
        validation=validation,
        frame_stride=frame_stride,
        threads=threads,
        device=device,
        seed=seed,
    )
    bar = tqdm(desc="encoder", unit="epoch", disable=quiet)

    def show(entry: dict) -> None:
        bar.set_postfix(lr=f"{entry['lr']:g}", val_mm=f"{entry['validation_mpjpe_mm']:.1f}")
        bar.update()

    result = train_encoder(stream, net, cfg, out, show)
    bar.close()
    done = "trained" if result.trained else "already trained"
    click.echo(
        f"{result.encoder.path}: {done}; {backbone} backbone, {views} views of {w}x{h}, latent "
        f"{views * (SmallCNN if backbone == 'small' else ResNet18).features}; validation MPJPE {result.validation_mpjpe_mm:.1f} mm "
        f"(the mean pose: {result.mean_pose_mpjpe_mm:.1f} mm) at epoch {result.epoch}, lr {result.lr:g}; "
        f"fitting MPJPE {result.train_mpjpe_mm:.1f} mm; {result.fit_sequences} fitting and "
        f"{result.validation_sequences} validation sequences of the training split; SHA-256 {result.encoder.sha256}"
    )
