"""``simxr-data``'s lazy command group: ``--help`` lists every command with its own short help
while importing none of their modules, and a command's module is imported when it runs."""

from __future__ import annotations

import importlib
import subprocess
import sys

import click
from click.testing import CliRunner

from simxr_data.cli import COMMANDS, main


def test_every_lazy_line_is_the_commands_own_short_help():
    for name, (target, line) in COMMANDS.items():
        module, _, attribute = target.partition(":")
        command = getattr(importlib.import_module(module), attribute)
        assert isinstance(command, click.Command)
        assert command.name == name
        assert command.get_short_help_str(200) == line, name


def test_help_lists_every_command_and_imports_none_of_them():
    code = (
        "import sys\n"
        "from click.testing import CliRunner\n"
        "from simxr_data.cli import main\n"
        "out = CliRunner().invoke(main, ['--help']).output\n"
        "print(out)\n"
        "print('LOADED', sorted(m for m in sys.modules if m.startswith('simxr_data.') and not m.startswith("
        "('simxr_data.cli', 'simxr_data.errors', 'simxr_data.pool', 'simxr_data.signals'))))\n"
        "print('HEAVY', sorted(m for m in ('torch', 'pyrender', 'matplotlib', 'numpy') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    rows = {
        row.split()[0]: " ".join(row.split()[1:4])
        for row in out.split("Commands:")[1].splitlines()
        if row[2:3] != " " and row.strip() and not row.startswith(("LOADED", "HEAVY"))
    }
    assert rows == {name: " ".join(line.split()[:3]) for name, (_, line) in COMMANDS.items()}
    assert "LOADED []" in out
    assert "'torch'" not in out and "'pyrender'" not in out and "'matplotlib'" not in out


def test_a_command_runs_and_shows_its_help_through_the_group():
    runner = CliRunner()
    result = runner.invoke(main, ["rig", "list"])
    assert result.exit_code == 0 and "rigs folder:" in result.output
    result = runner.invoke(main, ["render", "--help"])
    assert result.exit_code == 0 and "--rig" in result.output
    result = runner.invoke(main, ["no-such-command"])
    assert result.exit_code == 2 and "No such command 'no-such-command'" in result.output
