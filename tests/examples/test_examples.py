"""Every example runs, on tiny data, so none can rot; examples/README.md lists each of them.

The Python examples run in this process as scripts (``runpy``, their own ``__main__`` and
arguments); the shell example runs the real command line."""

from __future__ import annotations

import json
import os
import re
import runpy
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
ARIA_JSON = ROOT.parent / "shared" / "reference" / "aria_gen1_factory_calibration_1WM103600M1292.json"


def run_example(name: str, *args: str, capsys) -> str:
    """Run examples/NAME as ``python examples/NAME ARGS`` would, in this process; its stdout."""
    argv = sys.argv
    sys.argv = [str(EXAMPLES / name), *map(str, args)]
    try:
        runpy.run_path(str(EXAMPLES / name), run_name="__main__")
    finally:
        sys.argv = argv
    return capsys.readouterr().out


def test_the_readme_lists_every_example_with_its_time():
    readme = (EXAMPLES / "README.md").read_text()
    files = sorted(p.name for p in EXAMPLES.iterdir() if p.suffix in (".py", ".sh", ".json"))
    for name in files:
        row = next((line for line in readme.splitlines() if f"`{name}`" in line and line.startswith("|")), None)
        assert row is not None, f"examples/README.md does not list {name}"
        if name.endswith((".py", ".sh")):
            assert re.search(r"\d+ (s|min)", row), f"examples/README.md gives no time for {name}"


def test_motion_library_quickstart(tmp_path, capsys):
    out = run_example("motion_library_quickstart.py", tmp_path / "motions", capsys=capsys)
    assert "sequences written" in out and "problems: none" in out


def test_render_and_read(tmp_path, capsys):
    out = run_example("render_and_read.py", "--tiny", "--out", tmp_path / "ds", capsys=capsys)
    assert "2 sequences, cameras ('cam0', 'cam1', 'cam2', 'cam3')" in out
    assert "images (2, 4, 4, 1, 60, 80), joints (2, 4, 24, 3)" in out


def test_own_headset(tmp_path, capsys):
    args = ["--tiny", "--out", tmp_path]
    if ARIA_JSON.is_file():  # a real Aria factory calibration, when ../shared is there
        args += ["--aria-calibration", ARIA_JSON]
    out = run_example("own_headset.py", *args, capsys=capsys)
    assert "rig my-headset: 2 cameras" in out and (tmp_path / "my_headset.png").is_file()
    assert (tmp_path / "my_ds" / "preview.png").is_file() and (tmp_path / "my_ds" / "index.parquet").is_file()
    if ARIA_JSON.is_file():
        assert "imported my-aria: camera-slam-left, camera-slam-right" in out and (tmp_path / "my_aria.yaml").is_file()


@pytest.fixture(scope="module")
def runs(tmp_path_factory, quest_dir) -> Path:
    out = tmp_path_factory.mktemp("example_runs")
    argv = sys.argv
    sys.argv = ["train_evaluate_report.py", "--tiny", "--dataset", str(quest_dir), "--out", str(out)]
    try:
        runpy.run_path(str(EXAMPLES / "train_evaluate_report.py"), run_name="__main__")
    finally:
        sys.argv = argv
    return out


def test_train_evaluate_report_through_the_api(runs):
    for run in ("simxr", "kinpoly_v"):
        assert json.loads((runs / run / "test.json").read_text())["format"] == "simxr-eval"
    assert (runs / "report" / "report.html").is_file() and (runs / "report" / "table2.csv").is_file()


def test_train_evaluate_report_through_the_cli(tmp_path, quest_dir):
    env = {**os.environ, "TINY": "1"}
    done = subprocess.run(
        ["bash", str(EXAMPLES / "train_evaluate_report.sh"), str(quest_dir), str(tmp_path / "runs")],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    for run in ("simxr", "unrealego"):
        assert json.loads((tmp_path / "runs" / run / "test.json").read_text())["format"] == "simxr-eval"
    assert (tmp_path / "runs" / "report" / "report.html").is_file()


def test_aria_trajectory(tmp_path, runs, capsys):
    out = run_example("aria_trajectory.py", "--tiny", "--checkpoint", runs / "simxr", "--out", tmp_path, capsys=capsys)
    assert "closed_loop_trajectory.csv" in out and "| until fall |" in out
    assert json.loads((tmp_path / "headset.json").read_text())["frames"] == 61
    assert (tmp_path / "avatar.gif").is_file()


def test_foxglove_layout_names_topics_the_shards_hold(tmp_path, quest_dir, capsys):
    out = run_example("foxglove.py", quest_dir, "--layout", tmp_path / "layout.json", capsys=capsys)
    assert "/cam0/joints" in out and "3D panel: the camera's frustum" in out
    layout = json.loads((tmp_path / "layout.json").read_text())
    assert layout == json.loads((EXAMPLES / "foxglove_layout.json").read_text())  # the shipped one: quest2's
    with open(min(quest_dir.glob("*.mcap")), "rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    named = set(re.findall(r'"(/[a-z0-9_/-]+)"', json.dumps(layout)))
    assert len(named) == 14 and named <= topics, named - topics
