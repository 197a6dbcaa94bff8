"""``simxr-bench train kinpoly-v`` and ``eval kinpoly-v``: thin shells over the library."""

from __future__ import annotations

from pathlib import Path

import click

from simxr_data.errors import InputError

METHOD = "kinpoly_v"


def _train_options(f):
    options = [
        click.option("--dataset", required=True, type=click.Path(path_type=Path),
                     help="Rendered dataset (simxr-data render); its train split is used."),
        click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path),
                     help="Run folder: checkpoint.pt, config.json, log.jsonl, curve.png. Re-run the same "
                          "command to resume."),
        click.option("--teacher", type=click.Choice(["tracking"]), default="tracking", show_default=True,
                     help="Imitator that tracks each predicted pose (in training and evaluation)."),
        click.option("--teacher-residual", default=0.3, show_default=True, type=click.FloatRange(0.0),
                     help="The tracking teacher's residual force bound (x body weight); 0: none."),
        click.option("--backbone", type=click.Choice(["resnet18", "small"]), default="resnet18", show_default=True,
                     help="resnet18: SimXR's (GroupNorm); small: a narrow CNN for CPU work, not the paper's."),
        click.option("--norm", type=click.Choice(["group", "batch"]), default="group", show_default=True,
                     help="Backbone normalisation."),
        click.option("--no-vision", is_flag=True, help="Image latent zeros, backbone not run."),
        click.option("--no-headset", is_flag=True, help="No headset feature."),
        click.option("--headset-feature", type=click.Choice(["code24", "paper9"]), default="code24",
                     show_default=True, help="code24: SimXR's code (24-d); paper9: the paper's 9-d form."),
        click.option("--no-hard-negatives", is_flag=True, help="Uniform sequence sampling throughout."),
        click.option("--teacher-mix", default=0.0, show_default=True, type=click.FloatRange(0.0, 1.0),
                     help="Share of the first epoch's steps tracked towards the true next frame instead of the "
                          "prediction (a warm-up; 0: the prediction always, as KinPoly)."),
        click.option("--teacher-mix-epochs", default=0, show_default=True, type=click.IntRange(0),
                     help="Epochs over which that share falls linearly to 0."),
        click.option("--epochs", default=100, show_default=True, type=click.IntRange(1),
                     help="Epochs (each: envs x horizon samples)."),
        click.option("--envs", default=16, show_default=True, type=click.IntRange(1), help="Environments."),
        click.option("--horizon", default=32, show_default=True, type=click.IntRange(1),
                     help="Steps per environment per epoch."),
        click.option("--mini-epochs", default=6, show_default=True, type=click.IntRange(1),
                     help="Passes over each epoch's samples."),
        click.option("--minibatch", default=1024, show_default=True, type=click.IntRange(1), help="Samples per Adam step."),
        click.option("--replay", default=0, show_default=True, type=click.IntRange(0),
                     help="Samples of the aggregated visited states to train on (0: the latest epoch only)."),
        click.option("--lr", default=5e-4, show_default=True, type=click.FloatRange(0.0, min_open=True),
                     help="Adam learning rate (SimXR's)."),
        click.option("--eval-every", default=10, show_default=True, type=click.IntRange(0),
                     help="Epochs between evaluations of every training sequence (hard negatives; 0: never)."),
        click.option("--checkpoint-every", default=5, show_default=True, type=click.IntRange(1),
                     help="Epochs between checkpoints."),
        click.option("--workers", default=2, show_default=True, type=click.IntRange(0),
                     help="Simulation processes (0: in this one)."),
        click.option("--threads", default=1, show_default=True, type=click.IntRange(1), help="Torch threads."),
        click.option("--device", default="cpu", show_default=True, help="Torch device of the network (cuda on a GPU)."),
        click.option("--max-minutes", type=click.FloatRange(0.0, min_open=True),
                     help="Stop (with a checkpoint) once this much wall time has passed; re-run to go on."),
        click.option("--seed", default=0, show_default=True, type=click.IntRange(0), help="Seed of every random draw."),
        click.option("--quiet", is_flag=True, help="No progress bar."),
    ]  # fmt: skip
    for option in reversed(options):
        f = option(f)
    return f


@click.command("kinpoly-v")
@_train_options
def train_kinpoly_v_command(dataset, out, teacher, teacher_residual, backbone, norm, no_vision, no_headset,
                            headset_feature, no_hard_negatives, teacher_mix, teacher_mix_epochs, epochs, envs,
                            horizon, mini_epochs, minibatch, replay, lr, eval_every, checkpoint_every, workers,
                            threads, device, max_minutes, seed, quiet) -> None:  # fmt: skip
    """Train KinPoly-v: SimXR's inputs -> the next kinematic pose and velocity, which the
    teacher tracks in simulation.

    Supervised on the reference's next frame (KinPoly's weights: root position and
    rotation 50, joint rotations 1, velocities 1, body positions 10) at the states
    the simulation visits while KinPoly-v drives the humanoid. Kill it at any time:
    the same command resumes from the last checkpoint.

    \b
    Examples:
      simxr-bench train kinpoly-v --dataset data/quest2 --out runs/kinpoly_v
      simxr-bench train kinpoly-v --dataset data/quest2 --out runs/kp-cpu --backbone small --minibatch 256
    """
    from tqdm import tqdm

    from ..policies.kinpoly_v.config import KinPolyVConfig
    from ..policies.simxr.model import parameter_count
    from ..sensors import SensorStream
    from ..train.kinpoly_v import KinPolyTrainConfig, KinPolyVTrainer

    stream = SensorStream(dataset)
    views, h, w = stream.image_shape
    network = KinPolyVConfig(views=views, image_size=(h, w), backbone=backbone, norm=norm, vision=not no_vision,
                             headset=not no_headset, headset_feature=headset_feature, teacher=teacher,
                             teacher_residual=teacher_residual)  # fmt: skip
    cfg = KinPolyTrainConfig(epochs=epochs, num_envs=envs, horizon=horizon, mini_epochs=mini_epochs,
                             minibatch=minibatch, replay=replay, lr=lr, eval_every=eval_every,
                             checkpoint_every=checkpoint_every, hard_negatives=not no_hard_negatives,
                             teacher_mix=teacher_mix, teacher_mix_epochs=teacher_mix_epochs, teacher=teacher,
                             teacher_residual=teacher_residual, workers=workers, threads=threads, device=device,
                             seed=seed)  # fmt: skip
    trainer = KinPolyVTrainer(stream, network, cfg, out)
    count, mb = parameter_count(trainer.model)
    click.echo(f"KinPoly-v: {count:,} parameters, {mb:.1f} MB (paper: 98.9 MB); "
               f"{'no backbone (--no-vision)' if no_vision else 'backbone ' + backbone}, {views} views of {w}x{h}; "
               f"teacher {teacher} (residual bound {teacher_residual:g}); {len(trainer.train_seqs)} training "
               f"sequences; starting at epoch {trainer.epoch}")  # fmt: skip
    bar = tqdm(total=epochs, initial=trainer.epoch, desc="kinpoly-v", unit="epoch", disable=quiet)
    recent = {"succ": float("nan")}

    def show(log: dict) -> None:
        if "train_succ" in log:
            recent["succ"] = log["train_succ"]
        bar.set_postfix(samples_s=f"{log['samples_per_second']:.0f}", loss=f"{log['loss']:.3f}",
                        succ=f"{100 * recent['succ']:.0f}%")  # fmt: skip
        bar.update()

    ckpt = trainer.train(show, None if max_minutes is None else 60.0 * max_minutes)
    bar.close()
    evals = [h for h in ckpt.history if "train_succ" in h]
    last = f"; last evaluation: Succ {100 * evals[-1]['train_succ']:.1f} % on the training sequences" if evals else ""
    click.echo(f"{out}: epoch {ckpt.epoch}, {ckpt.samples:,} samples{last}")


@click.command("kinpoly-v")
@click.option("--checkpoint", required=True, type=click.Path(path_type=Path),
              help="Run folder (or its checkpoint.pt) of simxr-bench train kinpoly-v.")
@click.option("--dataset", required=True, type=click.Path(path_type=Path), help="Rendered dataset to evaluate on.")
@click.option("--split", type=click.Choice(["test", "train", "all"]), default="test", show_default=True,
              help="Sequences to evaluate.")
@click.option("--envs", default=8, show_default=True, type=click.IntRange(1), help="Environments run at once.")
@click.option("--workers", default=2, show_default=True, type=click.IntRange(0), help="Simulation processes.")
@click.option("--threads", default=1, show_default=True, type=click.IntRange(1), help="Torch threads.")
@click.option("--device", default="cpu", show_default=True, help="Torch device of the network (cuda on a GPU).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the table as JSON (simxr-eval format, what simxr-bench report reads).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def eval_kinpoly_v_command(checkpoint, dataset, split, envs, workers, threads, device, out, quiet) -> None:
    """Evaluate a trained KinPoly-v closed loop: every sequence of the split from its first
    frame, each predicted pose tracked by the teacher in simulation.

    Prints Succ, G-MPJPE, MPJPE, PA-MPJPE, acc and vel (failed sequences scored until
    the fall and PHC's way), per-joint PA-MPJPE, the in-frame / visible analysis and
    the speed.

    \b
    Example:
      simxr-bench eval kinpoly-v --checkpoint runs/kinpoly_v --dataset data/quest2 --out runs/kinpoly_v/test.json
    """
    table = evaluate_checkpoint(checkpoint, dataset, split, envs, workers, threads, not quiet, device)
    click.echo(table.to_markdown())
    if out:
        table.save(out)
        click.echo(f"wrote {out}")


def evaluate_checkpoint(checkpoint: Path, dataset: Path, split: str, envs: int = 8, workers: int = 2,
                        threads: int = 1, progress: bool = True, device: str = "cpu"):  # fmt: skip
    """The library function behind ``eval kinpoly-v``: load, check that checkpoint and
    dataset fit, evaluate closed loop (:func:`~simxr_bench.eval.method.evaluate_method`),
    label the table with its sources."""
    import torch

    from ..checkpoint import checkpoint_file
    from ..eval.method import evaluate_method
    from ..policies.registry import load_policy
    from ..policies.simxr.model import parameter_count
    from ..sensors import SensorStream

    torch.set_num_threads(threads)
    policy, ckpt = load_policy(checkpoint, METHOD)
    policy.model.to(device)
    stream = SensorStream(dataset)
    where = checkpoint_file(checkpoint)
    if ckpt.rig != stream.rig_name:
        raise InputError(where, f"was trained on the {ckpt.rig!r} rig; {dataset} is {stream.rig_name!r}: "
                                "evaluate on a dataset of the same rig")  # fmt: skip
    views, h, w = stream.image_shape
    cfg = policy.config
    if cfg.vision and (cfg.views, *cfg.image_size) != (views, h, w):
        raise InputError(where, f"expects {cfg.views} images of {cfg.image_size[1]}x{cfg.image_size[0]}; "
                                f"{dataset} has {views} of {w}x{h}")  # fmt: skip
    sequences = stream.split(split)
    if not sequences:
        raise InputError(dataset, f"has no sequences in the {split!r} split")
    table = evaluate_method(stream, policy, sequences, envs, workers, progress)
    count, mb = parameter_count(policy.model)
    table.source = {"checkpoint": str(where), "epoch": ckpt.epoch, "samples": ckpt.samples, "split": split,
                    "dataset": stream.identity(), "trained_on": ckpt.dataset}  # fmt: skip
    table.model = {"parameters": count, "size_mb": mb, "physics": True, "config": ckpt.config,
                   "train_config": ckpt.train_config, "teacher": cfg.teacher,
                   "teacher_residual": cfg.teacher_residual}  # fmt: skip
    return table
