"""``simxr-bench train simxr`` and ``eval simxr``: thin shells over the library."""

from __future__ import annotations

import click

from .student import eval_options, evaluate_and_print, shared_train_options, train_with_progress
from .vision import student_vision, vision_options


def train_simxr_options(f):
    options = [
        click.option(
            "--teacher-residual",
            default=0.3,
            show_default=True,
            type=click.FloatRange(0.0),
            help="The teacher's residual force bound (x body weight: the tracking teacher's, or the controller's "
            "under a residual teacher), which the student's predicted residual keeps to too; 0: none, and the "
            "student predicts PD targets only (a ppo teacher applies none: give 0 with it).",
        ),
        click.option("--gru", is_flag=True, help="A 512-unit GRU after the MLP (Table A.4)."),
        click.option(
            "--no-distill",
            is_flag=True,
            help="Ablation: no teacher; PPO with PHC's imitation reward trains the same network, with the "
            "same residual action held to --teacher-residual (--lr 3e-4 unless given).",
        ),
        click.option(
            "--teacher-mix",
            default=0.0,
            show_default=True,
            type=click.FloatRange(0.0, 1.0),
            help="DAgger's β of the first epoch: the chance that a step is driven by the teacher "
            "instead of the student (0: the student from the first step, as SimXR).",
        ),
        click.option(
            "--lr",
            type=click.FloatRange(0.0, min_open=True),
            help="Adam learning rate [distillation: 5e-4 (SimXR); --no-distill: 3e-4].",
        ),
    ]
    for option in reversed(options):
        f = option(f)
    return vision_options(shared_train_options(f))


@click.command("simxr")
@train_simxr_options
@click.pass_context
def train_simxr_command(
    ctx,
    dataset,
    out,
    teacher,
    teacher_residual,
    backbone,
    norm,
    no_vision,
    no_headset,
    headset_feature,
    gru,
    no_distill,
    no_hard_negatives,
    feasible_only,
    teacher_mix,
    teacher_mix_epochs,
    teacher_mix_samples,
    epochs,
    samples,
    envs,
    horizon,
    mini_epochs,
    minibatch,
    replay,
    lr,
    eval_every,
    checkpoint_every,
    workers,
    ray,
    threads,
    device,
    max_minutes,
    seed,
    quiet,
    encoder,
    mlp,
) -> None:
    """Distil the SimXR student from the teacher by DAgger on a rendered dataset.

    The student's action drives the simulation from the first epoch (unless
    --teacher-mix lets the teacher drive a share of the early steps); the teacher
    labels every state it visits; hard-negative mining re-weights the training
    sequences after each evaluation. Kill it at any time: the same command resumes
    from the last checkpoint.

    \b
    Examples:
      simxr-bench train simxr --dataset data/quest2 --out runs/simxr
      simxr-bench train simxr --dataset data/quest2 --out runs/cpu --backbone small --envs 16 --minibatch 256
      simxr-bench train simxr --dataset data/quest2 --out runs/novis --no-vision
      simxr-bench train simxr --dataset data/quest2 --out runs/frozen --encoder runs/encoder --mlp cpu
    """
    from ..policies.simxr.config import SimXRConfig
    from ..policies.simxr.model import parameter_count
    from ..sensors import SensorStream
    from ..train.distill import DistillConfig, DistillTrainer

    stream = SensorStream(dataset)
    lr = DistillConfig.lr if lr is None and not no_distill else lr
    views, h, w = stream.image_shape
    vision = student_vision(ctx, encoder, backbone, norm, no_vision, mlp)
    student = SimXRConfig(
        views=views,
        image_size=(h, w),
        **vision.fields(),
        vision=not no_vision,
        headset=not no_headset,
        headset_feature=headset_feature,
        gru=gru,
        residual=teacher_residual > 0,
        residual_bound=teacher_residual,
    )
    config_type, trainer_type = DistillConfig, DistillTrainer
    if no_distill:
        from ..train.ppo_student import RLConfig, StudentPPOTrainer

        config_type, trainer_type = RLConfig, StudentPPOTrainer
        if lr is None:
            lr = RLConfig.lr
        if teacher_mix > 0 or teacher_mix_samples > 0:
            raise click.UsageError("--teacher-mix needs a teacher; drop it with --no-distill")
        if teacher != "tracking":
            raise click.UsageError("--teacher names the teacher to distil from; drop it with --no-distill")
    cfg = config_type(
        epochs=epochs,
        num_envs=envs,
        horizon=horizon,
        mini_epochs=mini_epochs,
        minibatch=minibatch,
        replay=replay,
        lr=lr,
        eval_every=eval_every,
        checkpoint_every=checkpoint_every,
        hard_negatives=not no_hard_negatives,
        teacher_mix=teacher_mix,
        teacher_mix_epochs=teacher_mix_epochs,
        teacher_mix_samples=teacher_mix_samples,
        samples=samples,
        teacher=teacher,
        teacher_residual=teacher_residual,
        workers=workers,
        ray=ray,
        threads=threads,
        device=device,
        seed=seed,
        feasible_only=feasible_only,
    )
    trainer = trainer_type(stream, student, cfg, out, vision.encoder)
    count, mb = parameter_count(trainer.model)
    taught = "no teacher (--no-distill)" if no_distill else f"teacher {teacher} (residual bound {teacher_residual:g})"
    click.echo(
        f"SimXR student: {count:,} parameters, {mb:.1f} MB (paper: 59.7 MB); "
        f"{vision.describe(no_vision)}, "
        f"{views} views of {w}x{h}; {taught}; {len(trainer.train_seqs)} training sequences; "
        f"starting at epoch {trainer.epoch}"
    )
    train_with_progress(trainer, trainer.training_objective, max_minutes, quiet, out)


@click.command("simxr")
@eval_options("simxr")
def eval_simxr_command(
    checkpoint,
    dataset,
    headset_trajectory,
    protocol,
    split,
    feasible_only,
    envs,
    workers,
    ray,
    threads,
    device,
    out,
    video,
    quiet,
) -> None:
    """Evaluate a trained SimXR student: every sequence of the split from its first frame.

    Prints Succ, G-MPJPE, MPJPE, PA-MPJPE, acc and vel (failed sequences scored until
    the fall and PHC's way), per-joint PA-MPJPE, the in-frame / visible analysis and
    the speed.

    On ADT shards the real-data protocol applies (the mean body standing under the
    headset); --headset-trajectory drives the method from a real headset alone
    (Succ, head acc and vel, an avatar video; docs/real_data.md).

    \b
    Examples:
      simxr-bench eval simxr --checkpoint runs/simxr --dataset data/quest2 --out runs/simxr/test.json
      simxr-bench eval simxr --checkpoint runs/simxr_aria --dataset data/adt --out runs/simxr_aria/adt.json
      simxr-bench eval simxr --checkpoint runs/simxr_aria --headset-trajectory mps/trajectory --out walk.json
    """
    evaluate_and_print(
        "simxr",
        checkpoint,
        dataset,
        headset_trajectory,
        protocol,
        split,
        envs,
        workers,
        threads,
        device,
        out,
        video,
        quiet,
        feasible_only,
        ray,
    )
