"""``simxr-bench train kinpoly-v`` and ``eval kinpoly-v``: thin shells over the library."""

from __future__ import annotations

import click

from .student import eval_options, evaluate_and_print, shared_train_options, train_with_progress
from .vision import student_vision, vision_options

METHOD = "kinpoly_v"


def _train_options(f):
    options = [
        click.option(
            "--teacher-residual",
            default=0.3,
            show_default=True,
            type=click.FloatRange(0.0),
            help="The teacher's residual force bound (x body weight: the tracking teacher's, or the controller's "
            "under a residual teacher); 0: none.",
        ),
        click.option(
            "--teacher-mix",
            default=0.0,
            show_default=True,
            type=click.FloatRange(0.0, 1.0),
            help="Share of the first epoch's steps tracked towards the true next frame instead of the "
            "prediction (a warm-up; 0: the prediction always, as KinPoly).",
        ),
        click.option(
            "--lr",
            default=5e-4,
            show_default=True,
            type=click.FloatRange(0.0, min_open=True),
            help="Adam learning rate (SimXR's).",
        ),
    ]
    for option in reversed(options):
        f = option(f)
    return vision_options(shared_train_options(f))


@click.command("kinpoly-v")
@_train_options
@click.pass_context
def train_kinpoly_v_command(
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
    from ..policies.kinpoly_v.config import KinPolyVConfig
    from ..policies.simxr.model import parameter_count
    from ..sensors import SensorStream
    from ..train.kinpoly_v import KinPolyTrainConfig, KinPolyVTrainer

    stream = SensorStream(dataset)
    views, h, w = stream.image_shape
    vision = student_vision(ctx, encoder, backbone, norm, no_vision, mlp)
    network = KinPolyVConfig(
        views=views,
        image_size=(h, w),
        **vision.fields(),
        vision=not no_vision,
        headset=not no_headset,
        headset_feature=headset_feature,
        teacher=teacher,
        teacher_residual=teacher_residual,
    )
    cfg = KinPolyTrainConfig(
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
    trainer = KinPolyVTrainer(stream, network, cfg, out, vision.encoder)
    count, mb = parameter_count(trainer.model)
    click.echo(
        f"KinPoly-v: {count:,} parameters, {mb:.1f} MB (paper: 98.9 MB); "
        f"{vision.describe(no_vision)}, {views} views of {w}x{h}; "
        f"teacher {teacher} (residual bound {teacher_residual:g}); {len(trainer.train_seqs)} training "
        f"sequences; starting at epoch {trainer.epoch}"
    )
    train_with_progress(trainer, "kinpoly-v", max_minutes, quiet, out)


@click.command("kinpoly-v")
@eval_options("kinpoly-v")
def eval_kinpoly_v_command(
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
    """Evaluate a trained KinPoly-v closed loop: every sequence of the split from its first
    frame, each predicted pose tracked by the teacher in simulation.

    Prints Succ, G-MPJPE, MPJPE, PA-MPJPE, acc and vel (failed sequences scored until
    the fall and PHC's way), per-joint PA-MPJPE, the in-frame / visible analysis and
    the speed.

    On ADT shards the real-data protocol applies (the mean body standing under the
    headset); --headset-trajectory drives the method from a real headset alone
    (Succ, head acc and vel, an avatar video; docs/real_data.md).

    \b
    Examples:
      simxr-bench eval kinpoly-v --checkpoint runs/kinpoly_v --dataset data/quest2 --out runs/kinpoly_v/test.json
      simxr-bench eval kinpoly-v --checkpoint runs/kinpoly_v_aria --dataset data/adt --out runs/kinpoly_v_aria/adt.json
      simxr-bench eval kinpoly-v --checkpoint runs/kinpoly_v_aria --headset-trajectory mps/trajectory --out walk.json
    """
    evaluate_and_print(
        METHOD,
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
