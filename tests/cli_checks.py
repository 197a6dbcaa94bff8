"""What the command-line tests do alike: a bad input is one ``error:`` line and exit 2; a tiny
student trained and evaluated through the commands."""

from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner

from simxr_bench.cli import main as bench_main
from simxr_data.cli import main as data_main


def one_line_error(args: list[str], main=bench_main) -> str:
    """The one ``error:`` line of ``main args``, which must exit 2 without a traceback."""
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    lines = [line for line in res.output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, res.output
    return lines[0]


def import_builtin(lib: Path, activities: str, seconds: float) -> Path:
    """``simxr-data import`` one built-in clip of each of ``activities`` (comma-separated) into ``lib``."""
    args = ["import", "--out", str(lib), "--activities", activities, "--clips-per-activity", "1"]
    result = CliRunner().invoke(data_main, [*args, "--duration", str(seconds), "--quiet"])
    assert result.exit_code == 0, result.output
    return lib


#: a blind student small enough for a test: one epoch of 2 environments x 4 steps
TINY_STUDENT = ("--backbone", "small", "--no-vision", "--epochs", "1", "--envs", "2", "--horizon", "4")


def train_and_eval(command: str, dataset: Path, run: Path, out: Path, *eval_args: str) -> tuple[str, str]:
    """``train COMMAND`` a :data:`TINY_STUDENT` into ``run``, then ``eval COMMAND`` it on every
    sequence of ``dataset`` into ``out``; each must exit 0. Their outputs."""
    runner, common = CliRunner(), ("--workers", "0", "--quiet")
    train = ["train", command, "--dataset", str(dataset), "--out", str(run), *TINY_STUDENT, "--minibatch", "8"]
    trained = runner.invoke(bench_main, [*train, *common])
    assert trained.exit_code == 0, trained.output
    evaluate = ["eval", command, "--checkpoint", str(run), "--dataset", str(dataset), "--split", "all"]
    evaluated = runner.invoke(bench_main, [*evaluate, *eval_args, "--out", str(out), *common])
    assert evaluated.exit_code == 0, evaluated.output
    return trained.output, evaluated.output
