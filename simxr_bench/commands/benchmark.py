"""``simxr-bench run``: a thin shell over :mod:`simxr_bench.benchmark`."""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path

import click
from tqdm import tqdm

from ..benchmark import benchmark_steps, run_benchmark
from ..benchmark.runner import StepFailed, step_threads
from ..benchmark.scales import PAPER_COST, SCALES


@click.command("run")
@click.option(
    "--scale",
    type=click.Choice(list(SCALES)),
    default="smoke",
    show_default=True,
    help="smoke: the whole chain on tiny data (minutes); small: the 2-core CPU scale (under two hours "
    "with --jobs 2); paper: the paper's scale (a GPU machine).",
)
@click.option("--rig", default="quest2", show_default=True, help="quest2, aria or a rig YAML file.")
@click.option(
    "--out",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Benchmark folder (created; re-run the same command to resume).",
)
@click.option("--motions", help="A motion library (simxr-data import) to render instead of the built-in motions.")
@click.option(
    "--seed", default=0, show_default=True, type=click.IntRange(0), help="Seed of the dataset and of the first run."
)
@click.option(
    "--seeds",
    type=click.IntRange(1),
    help="Training seeds per run (SEED, SEED+1, ...) [the scale's: smoke 1, small 2, paper 1]; the report "
    "pools them into one row with intervals over sequences and seeds.",
)
@click.option(
    "--jobs",
    default=1,
    show_default=True,
    type=click.IntRange(1),
    help="Steps run at once, sharing the cores (2: two trainings side by side on 2 cores).",
)
@click.option("--device", default="cpu", show_default=True, help="Torch device of the networks (cuda on a GPU).")
@click.option("--dry-run", is_flag=True, help="Print the steps' commands (and, for paper, its cost) and stop.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def run_command(scale, rig, out, motions, seed, seeds, jobs, device, dry_run, quiet) -> None:
    """The whole benchmark: render the dataset, evaluate the teacher, train SimXR, its
    ablations (no vision, no headset, BN, GRU, PPO from scratch), KinPoly-v and
    UnrealEgo, evaluate each on the test split and write the report.

    Each step is one simxr-data / simxr-bench command (all listed in
    OUT/commands.sh, their output in OUT/logs/); finished steps are kept, so a killed
    run goes on where it stopped when the same command is run again. The report is
    OUT/report/report.html.

    \b
    Examples:
      simxr-bench run --scale smoke --out bench/            # about 10 minutes on 2 cores
      simxr-bench run --scale small --out bench_small/ --jobs 2
      simxr-bench run --scale paper --out bench_paper/ --device cuda --dry-run
    """
    steps = benchmark_steps(scale, rig, out, seed, motions, seeds)
    if scale == "paper" or dry_run:
        if scale == "paper":
            click.echo("The paper scale takes:")
            for what, cost in PAPER_COST.items():
                click.echo(f"  {what}: {cost}")
        if dry_run:
            click.echo(f"{len(steps)} steps:")
            threads = step_threads(steps, jobs)
            for s in steps:
                click.echo("  " + shlex.join(s.command(threads[s.name], device)))
            return
        if not device.startswith("cuda"):
            raise click.UsageError(
                "--scale paper needs a GPU (--device cuda); run --scale small on a CPU, or add "
                "--dry-run to see the plan"
            )

    bar = tqdm(total=len(steps), desc=f"benchmark ({scale})", unit="step", disable=quiet)
    running: set[str] = set()

    def event(kind: str, step, seconds: float) -> None:
        if kind == "start":
            running.add(step.name)
        else:
            running.discard(step.name)
            bar.update()
            if kind == "done":
                bar.write(f"{step.name}: {seconds / 60:.1f} min")
        bar.set_postfix_str(", ".join(sorted(running)))

    start = time.perf_counter()
    try:
        times = run_benchmark(scale, rig, out, seed, motions, jobs, device, event, seeds)
    except StepFailed as exc:
        bar.close()
        click.echo(f"error: {exc}", err=True)
        sys.exit(1)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: every step's process group is stopped; the CLI says which
        bar.close()
        raise
    bar.close()
    click.echo(
        f"{out}: {len(times)} steps run in {(time.perf_counter() - start) / 60:.1f} min "
        f"({len(steps) - len(times)} kept); report: {out / 'report' / 'report.html'}"
    )
