"""``simxr-data fit-smpl``: fit SMPL-24 to Aria Digital Twin skeletons."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click
from tqdm import tqdm

from ..adt.fit import FitConfig
from ..adt.fit_library import ADT_MIN_FRAMES, fit_adt
from ..adt.shards import AdtShardConfig, write_adt_shards
from ..motion import CANONICAL_FPS, MAX_SEQUENCE_FRAMES
from .base import option, size_option


def fit_options(command):
    """The options both ADT commands share: workers, shortest run, optimiser iterations, SMPL file."""
    options = [
        option(
            "--workers",
            min(2, os.cpu_count() or 1),
            click.IntRange(1),
            "ADT sequences processed in parallel (one process each).",
        ),
        option(
            "--min-frames",
            ADT_MIN_FRAMES,
            click.IntRange(1),
            "Shortest run of tracked frames kept (runs are cut where tracking was lost).",
        ),
        option(
            "--iterations",
            FitConfig.adam_iters,
            click.IntRange(1),
            "Adam iterations per fitting window (L-BFGS follows).",
        ),
        click.option(
            "--body-model",
            default=None,
            type=click.Path(exists=True, path_type=Path),
            help="Your SMPL model file (SMPL_NEUTRAL.pkl; needs pip install smplx): fit its betas too "
            "and use SMPL's skeleton at them. Default: the mean-shape skeleton with measured "
            "bone lengths.",
        ),
    ]
    for decorate in reversed(options):
        command = decorate(command)
    return command


def fit_config(iterations: int, body_model: Path | None) -> FitConfig:
    return FitConfig(adam_iters=iterations, smpl_model=str(body_model) if body_model else None)


@click.command("fit-smpl", short_help="Fit SMPL-24 to Aria Digital Twin skeletons into a motion library.")
@click.argument("path", type=click.Path(path_type=Path))
@click.option(
    "--out", required=True, type=click.Path(path_type=Path), help="Motion library to add the fitted clips to."
)
@click.option("--fps", default=CANONICAL_FPS, show_default=True, type=click.FloatRange(1.0))
@fit_options
def fit_smpl_command(path, out, workers, fps, min_frames, iterations, body_model):
    """Fit the SMPL-24 skeleton to ADT 3D joints (one ADT sequence folder or a folder of them).

    Writes MotionClips into the library OUT (with fits/<id>.npy residuals and
    fit_summary.parquet) and prints the fit error per sequence.
    """
    cfg = fit_config(iterations, body_model)
    report = fit_adt(
        path,
        out,
        fps=fps,
        workers=workers,
        min_frames=min_frames,
        cfg=cfg,
        progress=lambda name: click.echo(f"fitted {name}", err=True),
    )
    click.echo(f"{'sequence id':40s} {'frames':>6s} {'mean mm':>8s} {'max mm':>8s}")
    for row in report.summary:
        click.echo(f"{row['id']:40s} {row['frames']:6d} {row['mean_error_mm']:8.1f} {row['max_error_mm']:8.1f}")
    for item in report.skipped:
        click.echo(f"warning: skipped {item}", err=True)
    rate = report.fitted_frames / report.seconds if report.seconds else 0.0
    click.echo(
        f"{report.sequences} ADT sequences, {report.fitted_frames} frames fitted, {report.added} clips added "
        f"to {out} [{report.seconds:.1f} s, {rate:.0f} frames/s]"
    )


@click.command("adt-shards", short_help="Write ADT sequences (real SLAM images, fitted bodies) as dataset shards.")
@click.argument("path", type=click.Path(path_type=Path))
@option(
    "--rig",
    "aria",
    None,
    "The Aria rig whose mount (head -> headset) and output size apply; the camera calibration "
    "always comes from each sequence's video.vrs.",
)
@click.option(
    "--out", required=True, type=click.Path(path_type=Path), help="Dataset folder (created; re-run to resume)."
)
@click.option(
    "--output-size",
    callback=size_option,
    default=None,
    help="Stored WxH of the upright images [the rig's output size turned: 120x160].",
)
@option("--seed", 0, int, "Seed of the train/test split by sequence.")
@option("--test-fraction", 0.2, click.FloatRange(0.0, 1.0))
@option(
    "--max-frames",
    MAX_SEQUENCE_FRAMES,
    click.IntRange(2),
    "Longer runs are split into sequences of at most this many frames.",
)
@fit_options
def adt_shards_command(
    path, rig, out, output_size, seed, test_fraction, workers, min_frames, max_frames, iterations, body_model
):
    """Turn Aria Digital Twin sequences into the shard format of `simxr-data render`.

    PATH is one ADT sequence folder or a folder of them. Per frame: both SLAM
    images from video.vrs (turned upright, resized), the device pose as the
    headset pose, the VRS calibration, the SMPL-24 body fitted to the ADT
    skeleton as ground truth, in-frame flags of its joints. Open the result with
    simxr_data.Dataset, check it with `simxr-data verify`.
    """
    cfg = AdtShardConfig(
        path=path,
        out=out,
        rig=rig,
        output_size=output_size,
        seed=seed,
        test_fraction=test_fraction,
        min_frames=min_frames,
        max_frames=max_frames,
        fit=fit_config(iterations, body_model),
        workers=workers,
        command=tuple(sys.argv),
    )
    bar: list[tqdm] = []

    def progress(name: str, total: int) -> None:
        if not name:
            bar.append(tqdm(total=total, unit="sequence", desc="ADT sequences"))
            return
        bar[0].update(1)
        bar[0].set_postfix_str(name)

    try:
        report = write_adt_shards(cfg, progress)
    finally:
        if bar:
            bar[0].close()
    for item in report.skipped:
        click.echo(f"warning: skipped {item}", err=True)
    click.echo(
        f"{report.adt_sequences} ADT sequences -> {report.sequences} sequences, {report.frames} frames in "
        f"{report.out} ({report.shards_written} shards written, {report.shards_kept} kept) "
        f"[{report.seconds:.1f} s]"
    )
