"""What the commands of the simulated methods share (``train``/``eval`` of ``simxr`` and
``kinpoly-v``): their common options, the training shell with its progress bar, and the
evaluation shell."""

from __future__ import annotations

from pathlib import Path

import click

from simxr_data.cli.base import ray_option


def _teacher_option(ctx: click.Context, param: click.Parameter, value: str) -> str:
    """click callback of ``--teacher``: a teacher's name the registry builds, its checkpoint
    path made absolute and read once (:func:`~simxr_bench.policies.registry.resolve_teacher`);
    anything else is one line on stderr and exit 2."""
    from ..policies.registry import resolve_teacher

    return resolve_teacher(value, "--teacher")


def shared_train_options(f):
    """The options every simulated method's ``train`` command has, with one meaning."""
    options = [
        click.option(
            "--dataset",
            required=True,
            type=click.Path(path_type=Path),
            help="Rendered dataset (simxr-data render); its train split is used.",
        ),
        click.option(
            "--out",
            required=True,
            type=click.Path(file_okay=False, path_type=Path),
            help="Run folder: checkpoint.pt, config.json, log.jsonl, curve.png. Re-run the same command to resume.",
        ),
        click.option(
            "--teacher",
            default="tracking",
            show_default=True,
            metavar="NAME[:CHECKPOINT]",
            callback=_teacher_option,
            help="Privileged imitator: labels the student's states (simxr) or tracks each predicted pose "
            "(kinpoly-v). tracking: the inverse-dynamics teacher (no training); ppo:PATH or residual:PATH: a "
            "checkpoint of simxr-bench train imitator --kind ppo / --kind residual (a residual teacher's "
            "controller runs at --teacher-residual; KinPoly-v's evaluation reads the checkpoint again).",
        ),
        click.option(
            "--backbone",
            type=click.Choice(["resnet18", "small"]),
            default="resnet18",
            show_default=True,
            help="resnet18: the paper's (GroupNorm); small: a narrow CNN for CPU work, not the paper's.",
        ),
        click.option(
            "--norm",
            type=click.Choice(["group", "batch"]),
            default="group",
            show_default=True,
            help="Backbone normalisation (batch: the paper's BN ablation).",
        ),
        click.option("--no-vision", is_flag=True, help="Ablation: image latent zeros, backbone not run."),
        click.option("--no-headset", is_flag=True, help="Ablation: no headset feature."),
        click.option(
            "--headset-feature",
            type=click.Choice(["code24", "paper9"]),
            default="code24",
            show_default=True,
            help="code24: SimXR's code (24-d); paper9: the paper's 9-d form.",
        ),
        click.option("--no-hard-negatives", is_flag=True, help="Uniform sequence sampling throughout."),
        click.option(
            "--feasible-only",
            is_flag=True,
            help="Train on the sequences a humanoid can follow on a flat floor only (simxr-data info --check names the others: climbing, sitting on things, uneven ground).",
        ),
        click.option(
            "--teacher-mix-epochs",
            default=0,
            show_default=True,
            type=click.IntRange(0),
            help="Epochs over which --teacher-mix falls linearly to 0 (where --teacher-mix-samples is 0).",
        ),
        click.option(
            "--teacher-mix-samples",
            default=0,
            show_default=True,
            type=click.IntRange(0),
            help="Simulation samples over which --teacher-mix falls linearly to 0: a schedule that stays the "
            "same whatever --envs and --horizon are.",
        ),
        click.option(
            "--epochs",
            default=100,
            show_default=True,
            type=click.IntRange(1),
            help="Epochs (each: envs x horizon samples), where --samples is 0.",
        ),
        click.option(
            "--samples",
            default=0,
            show_default=True,
            type=click.IntRange(0),
            help="Sample budget: train until this many simulation samples (rounded up to whole epochs); "
            "0: --epochs. Runs compared in one table should share it (simxr-bench report marks those that do not).",
        ),
        click.option("--envs", default=16, show_default=True, type=click.IntRange(1), help="Environments."),
        click.option(
            "--horizon", default=32, show_default=True, type=click.IntRange(1), help="Steps per environment per epoch."
        ),
        click.option(
            "--mini-epochs",
            default=6,
            show_default=True,
            type=click.IntRange(1),
            help="Passes over each epoch's samples.",
        ),
        click.option(
            "--minibatch", default=1024, show_default=True, type=click.IntRange(1), help="Samples per Adam step."
        ),
        click.option(
            "--replay",
            default=0,
            show_default=True,
            type=click.IntRange(0),
            help="Samples of the aggregated data (DAgger's) to train on (0: the latest epoch only, as "
            "SimXR); at CPU scale a few 10,000 learn far faster.",
        ),
        click.option(
            "--eval-every",
            default=10,
            show_default=True,
            type=click.IntRange(0),
            help="Epochs between evaluations of every training sequence (hard negatives; 0: never).",
        ),
        click.option(
            "--checkpoint-every",
            default=5,
            show_default=True,
            type=click.IntRange(1),
            help="Epochs between checkpoints.",
        ),
        click.option(
            "--workers",
            default=2,
            show_default=True,
            type=click.IntRange(0),
            help="Simulation processes (0: in this one).",
        ),
        ray_option("the simulation workers", "The same results as local processes."),
        click.option(
            "--threads", default=1, show_default=True, type=click.IntRange(1), help="Torch threads for the network."
        ),
        click.option("--device", default="cpu", show_default=True, help="Torch device of the network (cuda on a GPU)."),
        click.option(
            "--max-minutes",
            type=click.FloatRange(0.0, min_open=True),
            help="Stop (with a checkpoint) once this much wall time has passed; re-run to go on. A run stopped "
            "so is incomplete: its evaluation says so and the report keeps it out of the orderings.",
        ),
        click.option("--seed", default=0, show_default=True, type=click.IntRange(0), help="Seed of every random draw."),
        click.option("--quiet", is_flag=True, help="No progress bar."),
    ]
    for option in reversed(options):
        f = option(f)
    return f


def train_with_progress(trainer, desc: str, max_minutes: float | None, quiet: bool, out: Path) -> None:
    """Run ``trainer.train`` under a progress bar (samples/s, loss, the latest training
    Succ) and print where it ended."""
    from tqdm import tqdm

    bar = tqdm(total=trainer.config.total_epochs, initial=trainer.epoch, desc=desc, unit="epoch", disable=quiet)
    recent = {"succ": float("nan")}

    def show(log: dict) -> None:
        if "train_succ" in log:
            recent["succ"] = log["train_succ"]
        bar.set_postfix(
            samples_s=f"{log['samples_per_second']:.0f}", loss=f"{log['loss']:.3f}", succ=f"{100 * recent['succ']:.0f}%"
        )
        bar.update()

    ckpt = trainer.train(show, None if max_minutes is None else 60.0 * max_minutes)
    bar.close()
    evals = [h for h in ckpt.history if "train_succ" in h]
    last = f"; last evaluation: Succ {100 * evals[-1]['train_succ']:.1f} % on the training sequences" if evals else ""
    left = (
        ""
        if ckpt.samples >= trainer.config.budget
        else f" (incomplete: budget {trainer.config.budget:,}; re-run to go on)"
    )
    click.echo(f"{out}: epoch {ckpt.epoch}, {ckpt.samples:,} samples{left}{last}")


def eval_options(train_command: str):
    """The options of a simulated method's ``eval`` command."""

    def decorate(f):
        options = [
            click.option(
                "--checkpoint",
                required=True,
                type=click.Path(path_type=Path),
                help=f"Run folder (or its checkpoint.pt) of simxr-bench train {train_command}.",
            ),
            click.option(
                "--dataset",
                type=click.Path(path_type=Path),
                help="Dataset to evaluate on: a render (simxr-data render) or ADT shards "
                "(simxr-data adt-shards). Give this or --headset-trajectory.",
            ),
            click.option(
                "--headset-trajectory",
                type=click.Path(path_type=Path),
                help="Instead of a dataset: a real headset's trajectory (an Aria MPS "
                "closed_loop_trajectory.csv or its folder), no images, no body ground truth: Succ, "
                "head acc and vel against it, and a video of the avatar.",
            ),
            click.option(
                "--protocol",
                type=click.Choice(["auto", "real", "synthetic"]),
                default="auto",
                show_default=True,
                help="real: SimXR's real-data protocol (the mean body standing under the headset, headset "
                "lifted to its standing head height; the ground truth only scores); synthetic: start "
                "from the dataset's body; auto: real for ADT shards, synthetic for renders.",
            ),
            click.option(
                "--split",
                type=click.Choice(["test", "train", "all"]),
                default="test",
                show_default=True,
                help="Sequences to evaluate.",
            ),
            click.option(
                "--feasible-only",
                is_flag=True,
                help="Evaluate the sequences a humanoid can follow on a flat floor only (the table shows feasible rows either way).",
            ),
            click.option(
                "--envs", default=8, show_default=True, type=click.IntRange(1), help="Environments run at once."
            ),
            click.option(
                "--workers", default=2, show_default=True, type=click.IntRange(0), help="Simulation processes."
            ),
            ray_option("the simulation workers", "The same results as local processes."),
            click.option("--threads", default=1, show_default=True, type=click.IntRange(1), help="Torch threads."),
            click.option(
                "--device", default="cpu", show_default=True, help="Torch device of the network (cuda on a GPU)."
            ),
            click.option(
                "--out",
                type=click.Path(dir_okay=False, path_type=Path),
                help="Write the result as JSON: the table (simxr-eval format, what simxr-bench report "
                "reads), or with --headset-trajectory the simxr-headset-eval format.",
            ),
            click.option(
                "--video",
                type=click.Path(dir_okay=False, path_type=Path),
                help="With --headset-trajectory: path stem of the avatar's video [beside --out: "
                "OUT_STEM_avatar; none without --out].",
            ),
            click.option("--quiet", is_flag=True, help="No progress bar."),
        ]
        for option in reversed(options):
            f = option(f)
        return f

    return decorate


def evaluate_and_print(
    method: str,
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
    feasible_only: bool = False,
    ray: str | None = None,
) -> None:
    """``eval <method>``: evaluate the checkpoint on a dataset or a headset trajectory (exactly
    one), print the result, write it with ``--out``."""
    from simxr_data.errors import InputError

    if (dataset is None) == (headset_trajectory is None):
        raise InputError(None, "give exactly one of --dataset and --headset-trajectory")
    if headset_trajectory is not None:
        from ..realdata.headset_eval import evaluate_headset_trajectory

        if feasible_only:
            raise InputError(
                headset_trajectory,
                "--feasible-only picks dataset sequences; a headset trajectory is one recording: drop it",
            )
        if protocol == "synthetic":
            raise InputError(
                headset_trajectory,
                "a headset trajectory has no body to start from: it is evaluated "
                "with the real-data protocol (drop --protocol synthetic)",
            )
        stem = video if video is not None else (out.with_name(out.stem + "_avatar") if out else None)
        result = evaluate_headset_trajectory(method, checkpoint, headset_trajectory, threads, device, stem, not quiet)
        click.echo(result.to_markdown())
        if out:
            result.save(out)
            click.echo(f"wrote {out}")
        return
    if video is not None:
        raise InputError(video, "--video needs --headset-trajectory (dataset evaluations write no video)")
    from ..eval.trained import evaluate_checkpoint

    table = evaluate_checkpoint(
        method, checkpoint, dataset, split, envs, workers, threads, not quiet, device, protocol, feasible_only, ray
    )
    click.echo(table.to_markdown())
    if table.source.get("protocol") == "real":
        real = table.source["real_protocol"]
        shifts = [1000 * v for v in real["height_shift_m"].values()]
        lifted = (
            f"{shifts[0]:.0f} mm" if max(shifts) - min(shifts) < 0.5 else f"{min(shifts):.0f} to {max(shifts):.0f} mm"
        )
        click.echo(
            f"protocol: real data (the mean body standing under the headset; headset lifted {lifted} to its "
            f"standing head height, {real['standing_head_height_m']:.3f} m; the fitted bodies only score)"
        )
    if out:
        table.save(out)
        click.echo(f"wrote {out}")
