"""``simxr-bench report``: a thin shell over :mod:`simxr_bench.report`."""

from __future__ import annotations

from pathlib import Path

import click

from ..report.media import MediaOptions
from ..report.tables import load_results
from ..report.write import write_report


@click.command("report")
@click.argument("sources", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path), help="Report folder.")
@click.option(
    "--sequence",
    default=None,
    metavar="NAME",
    help="Sequence of the error-over-time plot, contact sheet and video (default: the first one "
    "every evaluation's trajectories hold).",
)
@click.option(
    "--video-run",
    default=None,
    metavar="RUN",
    help="Run (the tables' run column, or its evaluation file) whose humanoid the video shows "
    "(default: the first physics method).",
)
@click.option("--video/--no-video", default=True, show_default=True, help="Render the video.")
@click.option(
    "--realism",
    multiple=True,
    type=click.Path(dir_okay=False, path_type=Path),
    metavar="FILE",
    help="A simxr-data realism JSON (realism.json): adds the synthetic-versus-real image-statistics section "
    "(repeatable).",
)
@click.option(
    "--video-seconds",
    default=10.0,
    show_default=True,
    type=click.FloatRange(min=0.1),
    help="Length of the video: the sequence's first seconds.",
)
def report_command(sources, out, sequence, video_run, video, video_seconds, realism) -> None:
    """The paper's tables and plots from saved evaluations (no re-evaluation).

    SOURCES: simxr-eval files (eval simxr --out), run folders holding them, and
    simxr-imitation files (eval imitator --out), all of one rig. Writes report.md,
    a self-contained report.html, one CSV per table and the plots, with the paper's
    published numbers beside each table. From the evaluations' trajectories
    sidecars and their dataset (when on this machine): the error over time and a
    contact sheet of one sequence, and a video of the simulated humanoid beside
    the reference (video.mp4, video.gif).

    \b
    Example:
      simxr-bench report runs/simxr runs/novis teacher.json --out report/
    """
    options = MediaOptions(sequence=sequence, video_run=video_run, video=video, video_seconds=video_seconds)
    written = write_report(load_results(list(sources)), out, options, list(realism))
    for note in written.notes:
        click.echo(f"note: {note}")
    click.echo(
        f"wrote {written.html} (and report.md, the tables' CSVs, the plots"
        f"{', the video' if any(p.suffix == '.gif' for p in written.files) else ''}) in {out}"
    )
