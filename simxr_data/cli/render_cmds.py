"""``simxr-data render``, ``verify`` and ``preview``: thin shells over the library."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..body import BODY_MODELS
from ..randomize.sampler import RANDOMIZE_MODES, SCENES
from ..randomize.sensor import SENSOR_MODELS
from ..scene_mesh.loading import UNITS, UP_AXES
from .base import ray_option
from .base import size_option as _size


@click.command("render", short_help="Render a worn headset's camera views into MCAP shards.")
@click.option(
    "--rig",
    default="quest2",
    show_default=True,
    help="A rig YAML file, or the file name of one in camera_rigs/ (`simxr-data rig list`).",
)
@click.option(
    "--motions",
    default="builtin",
    show_default=True,
    help="A motion library folder (simxr-data import) or 'builtin' (generated in memory).",
)
@click.option(
    "--out", required=True, type=click.Path(path_type=Path), help="Dataset folder (created; re-run to resume)."
)
@click.option(
    "--sequences", type=click.IntRange(1), default=None, help="Number of sequences [builtin: 8; library: all]."
)
@click.option(
    "--frames-per-sequence",
    type=click.IntRange(1),
    default=None,
    help="Frames per sequence (the first N) [builtin: 90; library: whole sequences].",
)
@click.option(
    "--workers", type=click.IntRange(1), default=1, show_default=True, help="Render processes (one renderer each)."
)
@ray_option(
    "the shards", "Same bytes as a local render; on a cluster OUT must be mounted at the same path on every node."
)
@click.option(
    "--collect",
    is_flag=True,
    help="With --ray, for clusters without a shared file system: each worker sends its finished shards to this "
    "machine, which writes them into OUT.",
)
@click.option("--seed", type=click.IntRange(0), default=0, show_default=True, help="Seed of every random draw.")
@click.option(
    "--randomize",
    type=click.Choice(RANDOMIZE_MODES),
    default="frame",
    show_default=True,
    help="Draw clothing, lights, background and sensor per frame (as the paper) or per sequence.",
)
@click.option(
    "--scene",
    type=click.Choice(SCENES),
    default="room",
    show_default=True,
    help="Around the body: a random room (floor with the body's shadow, walls, ceiling, furniture; "
    "the background shows through open sides) or the background alone, a sphere at infinity.",
)
@click.option(
    "--backgrounds",
    type=click.Path(path_type=Path),
    default=None,
    help="A folder of images for the environment: 2:1 images, .hdr and .exr as equirectangular panoramas, "
    "other photos as 90-degree pinhole views [default: procedural backgrounds].",
)
@click.option(
    "--textures",
    type=click.Path(path_type=Path),
    default=None,
    help="A folder of images for the room's floors and walls (each surface takes one half the time) "
    "[default: procedural planks, tiles, carpet, concrete, paint].",
)
@click.option(
    "--scene-mesh",
    type=click.Path(path_type=Path),
    default=None,
    help="Your own 3-D scene instead of the room: a glTF/GLB, OBJ or PLY file, or a folder of them (one drawn "
    "per sequence); the wearer is placed on its floor where the motion fits (docs/rendering.md).",
)
@click.option(
    "--scene-units",
    type=click.Choice(tuple(UNITS)),
    default=None,
    help="The scene files' units [as the file says; glTF: m; else m].",
)
@click.option(
    "--scene-up", type=click.Choice(UP_AXES), default=None, help="The scene files' up axis [glTF, OBJ: y; PLY: z]."
)
@click.option(
    "--scene-floor",
    type=float,
    default=None,
    help="The floor's height along the up axis, in the files' coordinates and units [found: the largest "
    "horizontal area near the lowest level].",
)
@click.option("--render-size", callback=_size, default=None, help="Render at WxH [rig default, 640x480].")
@click.option("--output-size", callback=_size, default=None, help="Store WxH images [rig default, 160x120].")
@click.option(
    "--body",
    type=click.Choice(BODY_MODELS),
    default="anny",
    show_default=True,
    help="Body model; smpl/smplx need --body-model (your own licensed model files, via smplx).",
)
@click.option("--body-model", type=click.Path(path_type=Path), default=None, help="SMPL/SMPL-X model file or folder.")
@click.option("--randomize-shape", is_flag=True, help="Random body shape per sequence (recorded).")
@click.option("--masks", is_flag=True, help="Also store a body mask per camera and frame.")
@click.option("--depth", is_flag=True, help="Also store range images (16-bit mm) per camera and frame.")
@click.option("--sequences-per-shard", type=click.IntRange(1), default=2, show_default=True)
@click.option(
    "--sensor-model",
    type=click.Choice(tuple(SENSOR_MODELS)),
    default="generic",
    show_default=True,
    help="The camera sensor's randomisation: generic (wide, noise at the stored size) or aria-slam (calibrated on "
    "real Aria SLAM frames, noise at the 640x480 sensor size; docs/rendering.md).",
)
@click.option("--quiet", is_flag=True, help="No progress bar.")
def render_command(
    rig,
    motions,
    out,
    sequences,
    frames_per_sequence,
    workers,
    ray,
    collect,
    seed,
    randomize,
    scene,
    backgrounds,
    textures,
    scene_mesh,
    scene_units,
    scene_up,
    scene_floor,
    render_size,
    output_size,
    body,
    body_model,
    randomize_shape,
    masks,
    depth,
    sequences_per_shard,
    sensor_model,
    quiet,
):
    """Render what a worn headset's cameras see into MCAP shards + index.parquet.

    \b
    Examples:
      simxr-data render --out data/quest2                      # small dataset, built-in motions
      simxr-data render --rig aria --motions motions/ --out data/aria --workers 4
      simxr-data render --out data/x --render-size 320x240 --randomize sequence
      simxr-data render --out data/scan --scene-mesh my_room.glb              # inside your own scene
      simxr-data render --out /nfs/simxr/big --sequences 5000 --workers 64 --ray auto   # on a Ray cluster
    """
    from ..render import RenderConfig, render_dataset

    cfg = RenderConfig(
        out=out,
        rig=rig,
        motions=motions,
        sequences=sequences,
        frames_per_sequence=frames_per_sequence,
        workers=workers,
        ray=ray,
        collect=collect,
        seed=seed,
        randomize=randomize,
        backgrounds=backgrounds,
        scene=scene,
        textures=textures,
        scene_mesh=scene_mesh,
        scene_units=scene_units,
        scene_up=scene_up,
        scene_floor=scene_floor,
        render_size=render_size,
        output_size=output_size,
        body=body,
        body_model=body_model,
        randomize_shape=randomize_shape,
        masks=masks,
        depth=depth,
        sequences_per_shard=sequences_per_shard,
        sensor_model=sensor_model,
        progress=not quiet,
        command=tuple(["simxr-data"] + sys.argv[1:]),
    )
    report = render_dataset(cfg)
    click.echo(
        f"{out}: {report.shards_written} shards written, {report.shards_kept} kept; "
        f"{report.frames_rendered} frames in {report.seconds:.1f} s ({report.fps:.2f} frames/s)"
    )


@click.command("verify", short_help="Check every shard of a rendered dataset.")
@click.argument("folder", type=click.Path(path_type=Path))
def verify_command(folder):
    """Check every shard of a dataset folder; exit 1 and name the bad shards if any."""
    from ..shards.verify import verify_dataset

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
@click.option("--rows", type=click.IntRange(1), default=4, show_default=True, help="Frames on the sheet.")
@click.option("--scale", type=click.IntRange(1, 8), default=2, show_default=True, help="Image magnification.")
@click.option("--video", type=click.Path(path_type=Path), default=None, help="Also write an MP4 of the sequence.")
def preview_command(folder, sequence, out, rows, scale, video):
    """Write a contact sheet (all cameras, a few frames, joints drawn) of a dataset."""
    from ..render.preview import contact_sheet

    path = contact_sheet(folder, out or Path(folder) / "preview.png", sequence, rows, scale, video)
    click.echo(f"wrote {path}" + (f" and {video}" if video else ""))
