"""``simxr-bench``: the benchmark's command line (thin shells over library functions)."""

from __future__ import annotations

import click

from simxr_data.cli.base import SimxrGroup


@click.group(cls=SimxrGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="simxr")
def main() -> None:
    """Simulate a MuJoCo humanoid driven by head-mounted sensors; train and evaluate
    SimXR, KinPoly-v and UnrealEgo with Succ, G-MPJPE, MPJPE, PA-MPJPE, acc and vel."""


from .commands.benchmark import run_command
from .commands.checkpoint import checkpoint_group
from .commands.imitator import eval_group, humanoid_command, train_group
from .commands.report import report_command

main.add_command(humanoid_command)
main.add_command(train_group)
main.add_command(eval_group)
main.add_command(report_command)
main.add_command(run_command)
main.add_command(checkpoint_group)
