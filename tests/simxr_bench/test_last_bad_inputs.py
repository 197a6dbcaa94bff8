"""The last unclean cases of issue 30, item 4, on the benchmark's side: SIGTERM to ``train``
and ``eval`` (one line, exit 143, no temporary file, workers gone) and a damaged clip under
``eval imitator --motions`` (named as not matching the library index, not numpy's advice)."""

from __future__ import annotations

import contextlib
import io
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from simxr_bench.cli import main as bench_main
from simxr_data.library import MotionLibrary
from tests.cli_checks import import_builtin
from tests.signal_checks import BENCH, children, temporaries, terminate_when


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> Path:
    return import_builtin(tmp_path_factory.mktemp("lib") / "lib", "walk,jog", 10)


def test_sigterm_to_train_is_one_line_exit_143(tmp_path, quest_dir):
    run = tmp_path / "run"
    cmd = [*BENCH, "train", "simxr", "--dataset", str(quest_dir), "--out", str(run), "--backbone", "small"]
    cmd += ["--envs", "2", "--horizon", "4", "--epochs", "1000", "--checkpoint-every", "1", "--workers", "2", "--quiet"]
    terminate_when(cmd, lambda p: (run / "checkpoint.pt").exists() and len(children(p.pid)) >= 2, "training")
    assert not temporaries(run)


def test_sigterm_to_eval_is_one_line_exit_143(library):
    cmd = [*BENCH, "eval", "imitator", "--motions", str(library), "--imitator", "tracking", "--workers", "2"]

    def workers(proc) -> bool:
        psutil = pytest.importorskip("psutil")
        found = 0
        for c in children(proc.pid):
            with contextlib.suppress(psutil.NoSuchProcess):  # it ended meanwhile
                found += "spawn_main" in " ".join(c.cmdline())
        return found >= 2

    terminate_when([*cmd, "--quiet"], workers, "running its workers")


def test_a_damaged_clip_is_named_as_not_matching_the_library_index(tmp_path, library):
    lib = tmp_path / "lib"
    shutil.copytree(library, lib)
    rows = list(MotionLibrary(lib).rows())
    damaged = lib / rows[0]["file"]
    with np.load(damaged) as z:  # the clip with one array turned into pickled objects, as a bad byte can
        arrays = {k: z[k] for k in z.files}
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as archive:
        for key, value in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, value.astype(object) if key == "local_quats" else value)
            archive.writestr(f"{key}.npy", member.getvalue())
    damaged.write_bytes(buf.getvalue())
    result = CliRunner().invoke(bench_main, ["eval", "imitator", "--motions", str(lib), "--imitator", "tracking"])
    assert result.exit_code == 2
    assert result.stderr.strip().splitlines() == [
        f"error: {damaged}: clip of {rows[0]['id']} does not match the library index (damaged?); re-import it"
    ]
    assert "allow_pickle" not in result.output
