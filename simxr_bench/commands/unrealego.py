"""``simxr-bench train unrealego`` and ``eval unrealego``: thin shells over the library."""

from __future__ import annotations

from pathlib import Path

import click

BACKBONES = ("resnet18", "small")


@click.command("unrealego")
@click.option(
    "--dataset",
    required=True,
    type=click.Path(path_type=Path),
    help="Rendered dataset (simxr-data render); its train split is used.",
)
@click.option(
    "--out",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Run folder: checkpoint.pt, config.json, log.jsonl, curve.png. Re-run the same command to resume.",
)
@click.option(
    "--backbone",
    type=click.Choice(BACKBONES),
    default="resnet18",
    show_default=True,
    help="resnet18: the paper's; small: a narrow CNN and a smaller autoencoder for CPU work, not the paper's.",
)
@click.option(
    "--norm",
    type=click.Choice(["batch", "group"]),
    default="batch",
    show_default=True,
    help="Backbone normalisation (UnrealEgo's ResNet keeps BatchNorm).",
)
@click.option(
    "--heatmap-joints",
    type=click.Choice(["seen", "no-head-neck"]),
    default="seen",
    show_default=True,
    help="seen: a heatmap for every joint in frame somewhere in the training images; no-head-neck: "
    "all but Neck and Head (SimXR's rule).",
)
@click.option(
    "--sigma",
    default=1.0,
    show_default=True,
    type=click.FloatRange(0.0, min_open=True),
    help="Target Gaussians' standard deviation (heatmap pixels, a quarter of the image's resolution).",
)
@click.option(
    "--heatmap-epochs",
    default=10,
    show_default=True,
    type=click.IntRange(0),
    help="Stage 1 epochs (passes over the training frames).",
)
@click.option(
    "--pose-epochs", default=10, show_default=True, type=click.IntRange(0), help="Stage 2 epochs (stage 1 frozen)."
)
@click.option("--batch", default=16, show_default=True, type=click.IntRange(2), help="Frames per Adam step.")
@click.option(
    "--lr",
    default=1e-3,
    show_default=True,
    type=click.FloatRange(0.0, min_open=True),
    help="Adam learning rate of both stages.",
)
@click.option("--no-lr-decay", is_flag=True, help="Constant lr (default: linear decay over each stage's second half).")
@click.option(
    "--frame-stride",
    default=1,
    show_default=True,
    type=click.IntRange(1),
    help="Train on every k-th frame of each sequence.",
)
@click.option(
    "--checkpoint-every",
    default=500,
    show_default=True,
    type=click.IntRange(1),
    help="Steps between checkpoints (also at every epoch's end).",
)
@click.option(
    "--feasible-only",
    is_flag=True,
    help="Train on the sequences a humanoid can follow on a flat floor only (simxr-data info --check names the others: climbing, sitting on things, uneven ground).",
)
@click.option(
    "--patience",
    default=0,
    show_default=True,
    type=click.IntRange(0),
    help="Hold out --validation of the training sequences and end each stage once its validation loss "
    "has not fallen for this many epochs (the epochs become upper bounds); 0: train every epoch, no validation.",
)
@click.option(
    "--validation",
    default=0.1,
    show_default=True,
    type=click.FloatRange(0.0, 1.0, min_open=True, max_open=True),
    help="With --patience: the share of the training sequences held out (the test split is never used).",
)
@click.option("--threads", default=1, show_default=True, type=click.IntRange(1), help="Torch threads.")
@click.option("--device", default="cpu", show_default=True, help="Torch device (cuda on a GPU).")
@click.option(
    "--max-minutes",
    type=click.FloatRange(0.0, min_open=True),
    help="Stop (with a checkpoint) once this much wall time has passed; re-run to go on.",
)
@click.option("--seed", default=0, show_default=True, type=click.IntRange(0), help="Seed of every random draw.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def train_unrealego_command(
    dataset,
    out,
    backbone,
    norm,
    heatmap_joints,
    sigma,
    heatmap_epochs,
    pose_epochs,
    batch,
    lr,
    no_lr_decay,
    frame_stride,
    checkpoint_every,
    feasible_only,
    patience,
    validation,
    threads,
    device,
    max_minutes,
    seed,
    quiet,
) -> None:
    """Train UnrealEgo (the paper's kinematic baseline): stage 1 heatmaps, then stage 2
    3D joints in the headset frame with stage 1 frozen. No simulation.

    Kill it at any time: the same command resumes from the last checkpoint.

    \b
    Examples:
      simxr-bench train unrealego --dataset data/quest2 --out runs/unrealego
      simxr-bench train unrealego --dataset data/quest2 --out runs/ue-cpu --backbone small --frame-stride 4
      simxr-bench train unrealego --dataset data/quest2 --out runs/ue-val --heatmap-epochs 30 --pose-epochs 30 --patience 2
    """
    from tqdm import tqdm

    from ..policies.simxr.model import parameter_count
    from ..policies.unrealego.config import UnrealEgoConfig
    from ..policies.unrealego.data import load_frames
    from ..sensors import SensorStream
    from ..train.unrealego import (
        UnrealEgoTrainConfig,
        UnrealEgoTrainer,
        choose_heatmap_joints,
        validation_sequences,
    )

    stream = SensorStream(dataset)
    train_seqs = stream.require_split("train", feasible_only)
    cfg = UnrealEgoTrainConfig(
        heatmap_epochs=heatmap_epochs,
        pose_epochs=pose_epochs,
        batch=batch,
        lr=lr,
        lr_decay=not no_lr_decay,
        frame_stride=frame_stride,
        checkpoint_every=checkpoint_every,
        threads=threads,
        device=device,
        seed=seed,
        feasible_only=feasible_only,
        patience=patience,
        validation=validation,
    )
    held_out = set(validation_sequences(train_seqs, cfg)) if patience else set()
    frames = load_frames(stream, [s for s in train_seqs if s not in held_out], frame_stride)
    views, h, w = frames.images.shape[1:]
    network = UnrealEgoConfig(
        views=views,
        image_size=(h, w),
        backbone=backbone,
        backbone_norm=norm,
        heatmap_joints=choose_heatmap_joints(heatmap_joints, frames),
        sigma=sigma,
    )
    trainer = UnrealEgoTrainer(stream, network, cfg, out, frames)
    count, mb = parameter_count(trainer.model)
    from simxr_data.skeleton import JOINT_NAMES

    dropped = [JOINT_NAMES[j] for j in range(len(JOINT_NAMES)) if j not in network.heatmap_joints]
    click.echo(
        f"UnrealEgo: {count:,} parameters, {mb:.1f} MB (paper: 554.5 MB); backbone {backbone}, {views} views "
        f"of {w}x{h} padded to {network.padded_size[1]}x{network.padded_size[0]}, heatmaps "
        f"{network.heatmap_size[1]}x{network.heatmap_size[0]} for {network.num_heatmaps} joints (none for: "
        f"{', '.join(dropped) or '-'}); {len(frames)} training frames; starting at step {trainer.steps}"
    )
    bar = tqdm(
        total=trainer.total_steps,
        initial=min(trainer.steps, trainer.total_steps),
        desc="unrealego",
        unit="step",
        disable=quiet,
    )

    def show(info: dict) -> None:
        extra = {"mpjpe_mm": f"{info['mpjpe_mm']:.0f}"} if "mpjpe_mm" in info else {}
        bar.set_postfix(stage=info["stage"], loss=f"{info['loss']:.4f}", **extra)
        bar.update()

    ckpt = trainer.train(show, None if max_minutes is None else 60.0 * max_minutes)
    bar.close()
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
    click.echo(f"{out}: {state} at step {trainer.steps}; " + "; ".join(p for p in parts if p))


@click.command("unrealego")
@click.option(
    "--checkpoint",
    required=True,
    type=click.Path(path_type=Path),
    help="Run folder (or its checkpoint.pt) of simxr-bench train unrealego.",
)
@click.option(
    "--dataset",
    type=click.Path(path_type=Path),
    help="Dataset to evaluate on: a render (simxr-data render) or ADT shards (simxr-data adt-shards).",
)
@click.option(
    "--headset-trajectory",
    type=click.Path(path_type=Path),
    help="Refused: UnrealEgo estimates the pose from the images alone, and a headset trajectory has none.",
)
@click.option(
    "--split",
    type=click.Choice(["test", "train", "all"]),
    default="test",
    show_default=True,
    help="Sequences to evaluate.",
)
@click.option(
    "--feasible-only",
    is_flag=True,
    help="Evaluate the sequences a humanoid can follow on a flat floor only (the table shows feasible rows either way).",
)
@click.option("--batch", default=64, show_default=True, type=click.IntRange(1), help="Frames per forward pass.")
@click.option("--threads", default=1, show_default=True, type=click.IntRange(1), help="Torch threads.")
@click.option("--device", default="cpu", show_default=True, help="Torch device (cuda on a GPU).")
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the table as JSON (simxr-eval format, what simxr-bench report reads).",
)
@click.option("--quiet", is_flag=True, help="No progress bar.")
def eval_unrealego_command(
    checkpoint, dataset, headset_trajectory, split, feasible_only, batch, threads, device, out, quiet
) -> None:
    """Evaluate a trained UnrealEgo on every frame of the split (no simulation).

    Prints device-relative MPJPE, PA-MPJPE, acc and vel (mm; no Succ, no G-MPJPE, as
    the paper), per-joint PA-MPJPE and the in-frame / visible analysis. On ADT shards
    this is the same per-frame evaluation on the real images (the pose is
    device-relative: no height protocol applies).

    \b
    Example:
      simxr-bench eval unrealego --checkpoint runs/unrealego --dataset data/quest2 --out runs/unrealego/test.json
    """
    from simxr_data.errors import InputError

    from ..eval.unrealego import evaluate_checkpoint, table_markdown

    if headset_trajectory is not None:
        raise InputError(
            headset_trajectory,
            "UnrealEgo estimates the pose from the images alone and a headset "
            "trajectory has none: evaluate it on a dataset (--dataset)",
        )
    if dataset is None:
        raise InputError(None, "give --dataset (the dataset to evaluate on)")
    table = evaluate_checkpoint(checkpoint, dataset, split, batch, threads, not quiet, device, feasible_only)
    click.echo(table_markdown(table))
    if out:
        table.save(out)
        click.echo(f"wrote {out}")
