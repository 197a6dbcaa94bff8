"""``simxr-data``: the dataset toolkit's command line.

Each command lives in its own module as a thin shell over a library function;
this module only assembles the group.
"""

from __future__ import annotations

import click

from .adt_cmds import adt_shards_command, fit_smpl_command
from .base import SimxrGroup
from .mesh_cmds import export_body_command
from .motion_cmds import import_command, info_command
from .realism_cmds import realism_command
from .render_cmds import preview_command, render_command, verify_command
from .rig_cmds import rig_group


@click.group(cls=SimxrGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="simxr")
def main() -> None:
    """Turn human motion into what a worn XR headset's cameras see.

    Motion comes from CMU BVH, AMASS npz or the built-in generator and is kept
    as a motion library (a folder of SMPL-24 clips plus index.parquet).
    """


main.add_command(import_command)
main.add_command(info_command)
main.add_command(fit_smpl_command)
main.add_command(adt_shards_command)

main.add_command(rig_group)

main.add_command(render_command)
main.add_command(verify_command)
main.add_command(preview_command)
main.add_command(export_body_command)
main.add_command(realism_command)
