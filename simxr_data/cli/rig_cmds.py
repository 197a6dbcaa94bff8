"""``simxr-data rig``: show, check and import camera rigs (thin shells over simxr_data.rig)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import click

from ..rig import load_rig, rigs_folder, save_rig, shipped_rig_names, upright_rig
from ..rig.aria import DEFAULT_CAMERAS, rig_from_aria_calibration
from ..rig.diagram import draw_rig, rig_summary
from .base import SimxrGroup, option


@click.group("rig", cls=SimxrGroup, short_help="Show, check and import camera rigs.")
def rig_group() -> None:
    """Camera rigs: the cameras of a headset and how it is worn (docs/cameras.md)."""


@rig_group.command("list", short_help="List the shipped rigs (camera_rigs/) and where they are.")
def list_command() -> None:
    """Print the folder of the shipped rigs and, per rig, its name and cameras. Any NAME.yaml
    in that folder is a rig that `--rig NAME` finds (camera_rigs/README.md)."""
    click.echo(f"rigs folder: {rigs_folder()}")
    for name in shipped_rig_names():
        rig = load_rig(name)
        click.echo(f"  {name}: {len(rig.cameras)} cameras ({', '.join(rig.labels)})")


@rig_group.command("show", short_help="Print a rig's cameras, FOVs, baselines; draw its frusta (PNG).")
@click.argument("rig")
@click.option(
    "--png",
    "png",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="where to write the diagram [default: ./<rig name>_rig.png]",
)
def show_command(rig: str, png: Path | None) -> None:
    """Print RIG's cameras, FOV per axis, baselines and axis angles; draw its frusta.

    RIG is a rig file (YAML) or the name of a shipped rig (`simxr-data rig list`).
    """
    loaded = load_rig(rig)
    click.echo(rig_summary(loaded))
    out = draw_rig(loaded, png or Path(f"{loaded.name}_rig.png"))
    click.echo(f"diagram: {out}")


@rig_group.command("check", short_help="Validate a rig file (exit 2 with the problem).")
@click.argument("rig")
def check_command(rig: str) -> None:
    """Validate RIG, a rig file or shipped rig name (exit 2 with a one-line error if bad)."""
    loaded = load_rig(rig)
    click.echo(f"ok: {loaded.name}: {len(loaded.cameras)} cameras ({', '.join(loaded.labels)})")


@rig_group.command("import-aria", short_help="Make a rig from an Aria device calibration JSON.")
@click.argument("calibration", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option(
    "--out",
    "out",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="rig file to write (YAML)",
)
@click.option(
    "--camera",
    "cameras",
    multiple=True,
    help="camera label to include (repeatable) [default: both SLAM cameras]",
)
@click.option("--subtype", default=None, help="device subtype DVT-S or DVT-L [default: from file]")
@option("--record", 0, None, "line of an online .jsonl file")
@click.option("--name", default=None, help="rig name [default: aria-<serial>]")
@option(
    "--parser",
    "auto",
    click.Choice(["auto", "projectaria", "own"]),
    "who reads the calibration: projectaria_tools, the own reader, or projectaria_tools where installed",
)
def import_aria_command(
    calibration: Path,
    out: Path,
    cameras: tuple[str, ...],
    subtype: str | None,
    record: int,
    name: str | None,
    parser: str,
) -> None:
    """Turn an Aria device calibration (factory JSON or MPS online calibration) into a rig."""
    rig = rig_from_aria_calibration(
        calibration, cameras or DEFAULT_CAMERAS, subtype=subtype, record=record, name=name, parser=parser
    )
    save_rig(rig, out)
    click.echo(f"wrote {out}: {rig.name}, {len(rig.cameras)} cameras ({', '.join(rig.labels)})")


@rig_group.command("upright", short_help="Write a rig whose camera images are turned upright.")
@click.argument("rig")
@click.option("--out", required=True, type=click.Path(dir_okay=False, path_type=Path), help="Rig file to write.")
def upright_command(rig: str, out: Path) -> None:
    """Write RIG with every camera turned by quarter turns so that its image rows run down
    the headset (Aria's SLAM cameras are mounted sideways; SimXR and `adt-shards` use them
    upright). The camera models stay exact; render and output sizes turn with them, so
    `simxr-data render --rig OUT` renders synthetic images in the layout of ADT's shards."""
    loaded = load_rig(rig)
    try:
        turned, turns = upright_rig(loaded)
    except ValueError as err:
        raise click.ClickException(str(err)) from None
    note = ", ".join(f"{label} {90 * k} deg" for label, k in turns.items())
    turned = replace(
        turned,
        name=f"{loaded.name}-upright",
        source=f"{loaded.source} Turned upright (clockwise: {note}) by simxr-data rig upright.",
    )
    save_rig(turned, out)
    click.echo(f"wrote {out}: {turned.name} ({note})")
