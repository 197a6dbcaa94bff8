"""``simxr-data``: the dataset toolkit's command line.

Each command lives in its own module as a thin shell over a library function;
this module only names them. A command's module is imported when that command
runs (:class:`~.base.LazyGroup`), so ``--help`` imports none of the libraries.
"""

from __future__ import annotations

import click

from .base import LazyGroup

#: name -> ("module:command", the line ``simxr-data --help`` lists: the command's short help)
COMMANDS: dict[str, tuple[str, str]] = {
    "import": (
        "simxr_data.cli.motion_cmds:import_command",
        "Import BVH, AMASS or built-in motion into a motion library.",
    ),
    "info": (
        "simxr_data.cli.motion_cmds:info_command",
        "Summarise a motion library (--check its kinematics and feasibility) or a rendered dataset.",
    ),
    "fit-smpl": (
        "simxr_data.cli.adt_cmds:fit_smpl_command",
        "Fit SMPL-24 to Aria Digital Twin skeletons into a motion library.",
    ),
    "adt-shards": (
        "simxr_data.cli.adt_cmds:adt_shards_command",
        "Write ADT sequences (real SLAM images, fitted bodies) as dataset shards.",
    ),
    "rig": ("simxr_data.cli.rig_cmds:rig_group", "Show, check and import camera rigs."),
    "render": ("simxr_data.cli.render_cmds:render_command", "Render a worn headset's camera views into MCAP shards."),
    "verify": ("simxr_data.cli.render_cmds:verify_command", "Check every shard of a rendered dataset."),
    "preview": ("simxr_data.cli.render_cmds:preview_command", "Contact sheet (and video) of a rendered dataset."),
    "export-body": (
        "simxr_data.cli.mesh_cmds:export_body_command",
        "One frame's body, headset and camera frusta as a .glb mesh file.",
    ),
    "realism": (
        "simxr_data.cli.realism_cmds:realism_command",
        "Image statistics of a rendered dataset against real frames.",
    ),
}


@click.group(cls=LazyGroup, lazy_commands=COMMANDS, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="simxr")
def main() -> None:
    """Turn human motion into what a worn XR headset's cameras see.

    Motion comes from CMU BVH, AMASS npz or the built-in generator and is kept
    as a motion library (a folder of SMPL-24 clips plus index.parquet).
    """
