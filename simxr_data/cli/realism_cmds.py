"""``simxr-data realism``: a thin shell over :func:`simxr_data.realism.run.realism`."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..realism.run import realism
from .base import option


@click.command("realism", short_help="Image statistics of a rendered dataset against real frames.")
@click.argument("dataset", type=click.Path(path_type=Path))
@click.option(
    "--real",
    "real",
    multiple=True,
    required=True,
    metavar="SOURCE",
    help="Real frames: an Aria VRS file (or a folder holding video.vrs), a dataset folder (ADT shards) or a "
    "folder of monochrome PNGs. Repeat for several sources; each is compared on its own.",
)
@click.option(
    "--out", required=True, type=click.Path(file_okay=False, path_type=Path), help="Folder for realism.json/.png."
)
@option(
    "--max-frames",
    240,
    click.IntRange(1),
    "Frames read per side (every camera of each), spread evenly over the sequences.",
)
def realism_command(dataset, real, out, max_frames) -> None:
    """Measure a rendered DATASET's image statistics against real headset frames.

    Both sides at the dataset's output size (real frames area-averaged from the
    sensor size), per image: mean, contrast, robust noise, saturated and black
    shares, vignetting and the radial profile inside the valid circle, the
    gradient-magnitude histogram and the power-spectrum slope. For each statistic:
    where the real 5th-95th percentiles fall among the synthetic images: covered,
    below, above or wider (docs/realism.md). Prints the table; writes
    realism.json (for simxr-bench report --realism) and realism.png.

    \b
    Example:
      simxr-data realism data/aria --real adt_sequence/video.vrs --real recording.vrs --out realism/
    """
    files = realism(dataset, real, out, max_frames, tuple(sys.argv))
    click.echo(files.table)
    click.echo(f"wrote {files.json} and {files.png}")
