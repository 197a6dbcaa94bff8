"""``simxr-bench --help`` imports no command module, ``train --help`` / ``eval --help`` no
trainer or evaluator; each command is imported when used, and listed as it describes itself."""

from __future__ import annotations

import ast
import subprocess
import sys

from click.testing import CliRunner
from click.utils import make_default_short_help

from simxr_bench.cli import COMMANDS, main
from simxr_bench.commands.methods import eval_group, train_group

PROBE = """
import sys
from click.testing import CliRunner
from simxr_bench.cli import main
result = CliRunner().invoke(main, {args!r})
assert result.exit_code == 0, result.output
print(sorted(m for m in sys.modules if m.startswith("simxr_bench.")))
"""


def _imported(args: list[str]) -> list[str]:
    code = PROBE.format(args=args)
    return ast.literal_eval(
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    )


def test_the_top_level_help_imports_no_command():
    assert _imported(["--help"]) == [
        "simxr_bench.cli",
        "simxr_bench.commands",
        "simxr_bench.commands.lazy",
        "simxr_bench.discovery",
        "simxr_bench.gl",
    ]


def test_the_method_groups_help_imports_no_trainer_or_evaluator():
    for group in ("train", "eval"):
        loaded = _imported([group, "--help"])
        assert "simxr_bench.policies.simxr.spec" in loaded  # the methods' specs list them
        assert not [m for m in loaded if m.split(".")[1] in ("train", "eval", "rollout")], loaded


def test_every_listed_command_resolves_and_describes_itself_as_listed():
    for group, listed in ((main, COMMANDS), (train_group, train_group.lazy), (eval_group, eval_group.lazy)):
        for name, (_, first_paragraph) in listed.items():
            command = group.get_command(None, name)
            assert command is not None and command.name == name
            for limit in (45, 60, 200):
                assert command.get_short_help_str(limit) == make_default_short_help(first_paragraph, limit), name
    assert "simxr      Distil the SimXR student" in CliRunner().invoke(main, ["train", "--help"]).output
