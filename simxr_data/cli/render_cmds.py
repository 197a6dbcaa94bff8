"""``simxr-data render``, ``verify`` and ``preview``: thin shells over the library."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..body import BODY_MODELS
from ..randomize.sampler import RANDOMIZE_MODES, SCENES
from ..randomize.sensor import SENSOR_MODELS
from ..render.dataset_plan import RenderConfig
from ..render.preview import contact_sheet
from ..render.run import render_dataset
from ..scene_mesh.loading import UNITS, UP_AXES
from ..shards.verify import verify_dataset
from .base import option, ray_option
from .base import size_option as _size


@click.command("render", short_help="Render a worn headset's camera views into MCAP shards.")
@option("--rig", "quest2", None, "A rig YAML file, or the file name of one in camera_rigs/ (`simxr-data rig list`).")
@option("--motions", "builtin", None, "A motion library folder (simxr-data import) or 'builtin' (generated in memory).")
@option("--out", None, click.Path(path_type=Path), "Dataset folder (created; re-run to resume).", required=True)
@option("--sequences", None, click.IntRange(1), "Number of sequences [builtin: 8; library: all].")
@option(
    "--frames-per-sequence",
    None,
    click.IntRange(1),
    "Frames per sequence (the first N) [builtin: 90; library: whole sequences].",
)
@option("--workers", 1, click.IntRange(1), "Render processes (one renderer each).")
@ray_option(
    "the shards", "Same bytes as a local render; on a cluster OUT must be mounted at the same path on every node."
)
@click.option(
    "--collect",
    is_flag=True,
    help="With --ray, for clusters without a shared file system: each worker sends its finished shards to this "
    "machine, which writes them into OUT.",
)
@option("--seed", 0, click.IntRange(0), "Seed of every random draw.")
@option(
    "--randomize",
    "frame",
    click.Choice(RANDOMIZE_MODES),
    "Draw clothing, lights, background and sensor per frame (as the paper) or per sequence.",
)
@option(
    "--scene",
    "room",
    click.Choice(SCENES),
    "Around the body: a random room (floor with the body's shadow, walls, ceiling, furniture; "
    "the background shows through open sides) or the background alone, a sphere at infinity.",
)
@option(
    "--backgrounds",
    None,
    click.Path(path_type=Path),
    "A folder of images for the environment: 2:1 images, .hdr and .exr as equirectangular panoramas, "
    "other photos as 90-degree pinhole views [default: procedural backgrounds].",
)
@option(
    "--textures",
    None,
    click.Path(path_type=Path),
    "A folder of images for the room's floors and walls (each surface takes one half the time) "
    "[default: procedural planks, tiles, carpet, concrete, paint].",
)
@option(
    "--scene-mesh",
    None,
    click.Path(path_type=Path),
    "Your own 3-D scene instead of the room: a glTF/GLB, OBJ or PLY file, or a folder of them (one drawn "
    "per sequence); the wearer is placed on its floor where the motion fits (docs/rendering.md).",
)
@option(
    "--scene-units", None, click.Choice(tuple(UNITS)), "The scene files' units [as the file says; glTF: m; else m]."
)
@option("--scene-up", None, click.Choice(UP_AXES), "The scene files' up axis [glTF, OBJ: y; PLY: z].")
@option(
    "--scene-floor",
    None,
    float,
    "The floor's height along the up axis, in the files' coordinates and units [found: the largest "
    "horizontal area near the lowest level].",
)
@option(
    "--scene-max-triangles",
    40_000,
    click.IntRange(0),
    "Level of detail: a scene of more triangles is drawn simplified to this many (quadric edge collapse; "
    "at the stored 160x120 the rest falls below a pixel); 0: draw every triangle.",
)
@click.option("--render-size", callback=_size, default=None, help="Render at WxH [rig default, 640x480].")
@click.option("--output-size", callback=_size, default=None, help="Store WxH images [rig default, 160x120].")
@option(
    "--body",
    "anny",
    click.Choice(BODY_MODELS),
    "Body model; smpl/smplx need --body-model (your own licensed model files, via smplx).",
)
@option("--body-model", None, click.Path(path_type=Path), "SMPL/SMPL-X model file or folder.")
@click.option("--randomize-shape", is_flag=True, help="Random body shape per sequence (recorded).")
@click.option("--masks", is_flag=True, help="Also store a body mask per camera and frame.")
@click.option("--depth", is_flag=True, help="Also store range images (16-bit mm) per camera and frame.")
@option("--sequences-per-shard", 2, click.IntRange(1))
@option(
    "--sensor-model",
    "generic",
    click.Choice(tuple(SENSOR_MODELS)),
    "The camera sensor's randomisation: generic (wide, noise at the stored size) or aria-slam (calibrated on "
    "real Aria SLAM frames, noise at the 640x480 sensor size; docs/rendering.md).",
)
@option(
    "--room-block",
    1,
    click.IntRange(1, 2),
    "The procedural room is ray cast once per N x N stored pixels: 1, every pixel (the fine detail real "
    "frames show, docs/realism.md); 2, a quarter of them, upsampled (about 15 % more frames/s at 160x120 and "
    "75 % more at 640x480 on a 2-core CPU; the room's detail halved).",
)
@click.option("--quiet", is_flag=True, help="No progress bar.")
def render_command(quiet: bool, **values) -> None:
    """Render what a worn headset's cameras see into MCAP shards + index.parquet.

    \b
    Examples:
      simxr-data render --out data/quest2                      # small dataset, built-in motions
      simxr-data render --rig aria --motions motions/ --out data/aria --workers 4
      simxr-data render --out data/x --render-size 320x240 --randomize sequence
      simxr-data render --out data/scan --scene-mesh my_room.glb              # inside your own scene
      simxr-data render --out /nfs/simxr/big --sequences 5000 --workers 64 --ray auto   # on a Ray cluster
    """
    cfg = RenderConfig(**values, progress=not quiet, command=tuple(["simxr-data"] + sys.argv[1:]))
    report = render_dataset(cfg)
    click.echo(
        f"{values['out']}: {report.shards_written} shards written, {report.shards_kept} kept; "
        f"{report.frames_rendered} frames in {report.seconds:.1f} s ({report.fps:.2f} frames/s)"
    )


@click.command("verify", short_help="Check every shard of a rendered dataset.")
@click.argument("folder", type=click.Path(path_type=Path))
def verify_command(folder):
    """Check every shard of a dataset folder; exit 1 and name the bad shards if any."""
    report = verify_dataset(folder)
    for warning in report.warnings:
        click.echo(f"warning: {warning}", err=True)
    for shard, problem in report.problems:
        click.echo(f"BAD {shard}: {problem}")
    click.echo(
        f"{folder}: {report.shards} shards, {report.sequences} sequences, {report.messages} messages: "
        + ("OK" if report.ok else f"{len(report.bad_shards)} bad")
    )
    if not report.ok:
        sys.exit(1)


@click.command("preview", short_help="Contact sheet (and video) of a rendered dataset.")
@click.argument("folder", type=click.Path(path_type=Path))
@click.option("--sequence", default=None, help="Sequence id [the first].")
@click.option("--out", type=click.Path(path_type=Path), default=None, help="PNG to write [FOLDER/preview.png].")
@option("--rows", 4, click.IntRange(1), "Frames on the sheet.")
@option("--scale", 2, click.IntRange(1, 8), "Image magnification.")
@click.option("--video", type=click.Path(path_type=Path), default=None, help="Also write an MP4 of the sequence.")
def preview_command(folder, sequence, out, rows, scale, video):
    """Write a contact sheet (all cameras, a few frames, joints drawn) of a dataset."""
    path = contact_sheet(folder, out or Path(folder) / "preview.png", sequence, rows, scale, video)
    click.echo(f"wrote {path}" + (f" and {video}" if video else ""))
