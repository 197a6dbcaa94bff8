"""``simxr-data export-body``: a thin shell over :func:`simxr_data.scene_mesh.body_export.export_body`."""

from __future__ import annotations

from pathlib import Path

import click

from ..scene_mesh.body_export import export_body


@click.command("export-body", short_help="One frame's body, headset and camera frusta as a .glb mesh file.")
@click.argument("dataset", type=click.Path(path_type=Path))
@click.option("--sequence", required=True, help="Sequence id (simxr-data info DATASET lists them).")
@click.option("--frame", type=click.IntRange(0), default=0, show_default=True, help="Frame index in the sequence.")
@click.option("--out", required=True, type=click.Path(path_type=Path), help="The .glb file to write.")
def export_body_command(dataset, sequence, frame, out):
    """Write the posed body of one rendered frame in the headset's world, with the headset and
    its cameras' frusta as small meshes, as glTF binary (y up, metres) for any 3-D viewer.

    \b
    Example:
      simxr-data export-body data/quest2 --sequence builtin_walk_0000 --frame 30 --out body.glb
    """
    r = export_body(dataset, sequence, frame, out)
    click.echo(
        f"wrote {r.path}: body {r.vertices:,} vertices / {r.faces:,} faces, headset, {len(r.cameras)} camera "
        f"frusta ({', '.join(r.cameras)}); joints within {1000 * r.joint_error_m:.2f} mm of the recorded ones"
    )
