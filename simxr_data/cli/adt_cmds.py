"""``simxr-data fit-smpl``: fit SMPL-24 to Aria Digital Twin skeletons."""

from __future__ import annotations

import os
from pathlib import Path

import click

from ..adt.fit import FitConfig
from ..adt.pipeline import ADT_MIN_FRAMES, fit_adt
from ..motion import CANONICAL_FPS


@click.command("fit-smpl", short_help="Fit SMPL-24 to Aria Digital Twin skeletons into a motion library.")
@click.argument("path", type=click.Path(path_type=Path))
@click.option("--out", required=True, type=click.Path(path_type=Path), help="Motion library to add the fitted clips to.")
@click.option("--workers", default=min(2, os.cpu_count() or 1), show_default=True, type=click.IntRange(1),
              help="Sequences fitted in parallel (one process each).")
@click.option("--fps", default=CANONICAL_FPS, show_default=True, type=click.FloatRange(1.0))
@click.option("--min-frames", default=ADT_MIN_FRAMES, show_default=True, type=click.IntRange(1),
              help="Shortest run of tracked frames kept (runs are cut where tracking was lost).")
@click.option("--iterations", default=FitConfig.adam_iters, show_default=True, type=click.IntRange(1),
              help="Adam iterations per window (L-BFGS follows).")
def fit_smpl_command(path, out, workers, fps, min_frames, iterations):
    """Fit the SMPL-24 skeleton to ADT 3D joints (one ADT sequence folder or a folder of them).

    Writes MotionClips into the library OUT (with fits/<id>.npy residuals and
    fit_summary.parquet) and prints the fit error per sequence.
    """
    cfg = FitConfig(adam_iters=iterations)
    report = fit_adt(path, out, fps=fps, workers=workers, min_frames=min_frames, cfg=cfg, progress=lambda name: click.echo(f"fitted {name}", err=True))
    click.echo(f"{'sequence id':40s} {'frames':>6s} {'mean mm':>8s} {'max mm':>8s}")
    for row in report.summary:
        click.echo(f"{row['id']:40s} {row['frames']:6d} {row['mean_error_mm']:8.1f} {row['max_error_mm']:8.1f}")
    for item in report.skipped:
        click.echo(f"warning: skipped {item}", err=True)
    rate = report.fitted_frames / report.seconds if report.seconds else 0.0
    click.echo(f"{report.sequences} ADT sequences, {report.fitted_frames} frames fitted, {report.added} clips added "
               f"to {out} [{report.seconds:.1f} s, {rate:.0f} frames/s]")
