"""``simxr-bench``: the benchmark's command line (thin shells over library functions).

The top-level group imports a command's module only when that command runs (or its
own ``--help`` is asked for), so ``simxr-bench --help`` stays quick while the command
modules import the library at their top."""

from __future__ import annotations

import click

from simxr_data.cli.base import SimxrGroup

from .commands.lazy import LazyCommands

#: name -> ("module:attribute", the first paragraph of its help, which ``simxr-bench --help`` shortens)
COMMANDS: dict[str, tuple[str, str]] = {
    "checkpoint": (
        "simxr_bench.commands.checkpoint:checkpoint_group",
        "Checkpoint files (the project's format: simxr_bench/checkpoint.py).",
    ),
    "eval": ("simxr_bench.commands.methods:eval_group", "Evaluate imitators and methods."),
    "humanoid": ("simxr_bench.commands.humanoid:humanoid_command", "Write the MuJoCo humanoid as an MJCF file."),
    "report": (
        "simxr_bench.commands.report:report_command",
        "The paper's tables and plots from saved evaluations (no re-evaluation).",
    ),
    "run": (
        "simxr_bench.commands.benchmark:run_command",
        (
            "The whole benchmark: render the dataset, evaluate the teacher, train SimXR, its ablations (no vision, "
            "no headset, BN, GRU, PPO from scratch), KinPoly-v and UnrealEgo, evaluate each on the test split and "
            "write the report."
        ),
    ),
    "train": ("simxr_bench.commands.methods:train_group", "Train imitators and methods."),
}


class LazyGroup(LazyCommands, SimxrGroup):
    """The top-level group: :class:`~simxr_bench.commands.lazy.LazyCommands` with the error
    handling of :class:`~simxr_data.cli.base.SimxrGroup`."""

    def __init__(self, *args, commands: dict[str, tuple[str, str]], **kwargs):
        super().__init__(*args, **kwargs)
        self.lazy = commands


@click.group(cls=LazyGroup, commands=COMMANDS, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="simxr")
def main() -> None:
    """Simulate a MuJoCo humanoid driven by head-mounted sensors; train and evaluate
    SimXR, KinPoly-v and UnrealEgo with Succ, G-MPJPE, MPJPE, PA-MPJPE, acc and vel."""
