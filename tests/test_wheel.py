"""The package as a user installs it: a wheel built from the checkout carries the rigs of
``camera_rigs/`` and renders with them from a fresh virtual environment, outside the checkout."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")
ROOT = Path(__file__).resolve().parents[1]
VERSION = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
#: what a wheel needs of the checkout (the tests, docs and benchmarks are not part of it)
SOURCES = ("pyproject.toml", "README.md", "simxr_data", "simxr_bench", "camera_rigs")


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 240) -> str:
    done = subprocess.run(cmd, check=False, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{cmd}: exit {done.returncode}\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    return done.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, Path, dict[str, str]]:
    """(wheel, venv python, environment): the wheel built with the setuptools already installed
    (no build isolation, no download), installed without dependencies into a venv that sees the
    system's site-packages (numpy, torch, pyrender, ...), so only the project comes from the wheel."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    for name in SOURCES:  # a copy, so the build leaves no build/ or egg-info in the checkout
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            src.mkdir(exist_ok=True)
            shutil.copy2(ROOT / name, src / name)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp), str(src)],
        tmp,
        env,
    )
    (wheel,) = tmp.glob("simxr-*.whl")
    env_dir = tmp / "venv"
    venv.EnvBuilder(system_site_packages=True, with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    # the system's pip, run by the venv's python, installs into the venv
    _run([str(python), "-m", "pip", "install", "--no-deps", "-q", str(wheel)], tmp, env)
    return wheel, python, env


def test_the_wheel_carries_the_rigs_and_the_version(installed):
    wheel, _, _ = installed
    assert wheel.name.startswith(f"simxr-{VERSION}-")
    names = set(zipfile.ZipFile(wheel).namelist())
    for f in ("quest2.yaml", "aria.yaml", "unrealego.yaml", "aria_slam_vignetting.json", "README.md"):
        assert f"camera_rigs/{f}" in names, f
    assert not any(n.startswith("simxr_data/rig/data/") for n in names)
    assert "simxr_bench/teachers/residual/data/cmu_builtin.pt" in names


@pytest.mark.slow
def test_the_installed_wheel_renders_with_shipped_rigs_outside_the_checkout(installed, tmp_path):
    _, python, env = installed
    bin_dir = python.parent
    where = _run(
        [str(python), "-c", "import simxr_data, camera_rigs; print(simxr_data.__file__); print(camera_rigs.__file__)"],
        tmp_path,
        env,
    )
    site = str(python.parent.parent)
    assert all(line.startswith(site) for line in where.split()), where  # the wheel's copy, not the checkout's
    for tool in ("simxr-data", "simxr-bench"):
        assert _run([str(bin_dir / tool), "--version"], tmp_path, env).strip().endswith(f"version {VERSION}")
    listed = _run([str(bin_dir / "simxr-data"), "rig", "list"], tmp_path, env)
    assert f"rigs folder: {site}" in listed and "quest2: 4 cameras" in listed
    for rig in ("quest2", "aria"):
        out = tmp_path / rig
        _run(
            [str(bin_dir / "simxr-data"), "render", "--rig", rig, "--out", str(out), "--sequences", "1"]
            + ["--frames-per-sequence", "2", "--render-size", "160x120", "--output-size", "80x60", "--quiet"],
            tmp_path,
            env,
        )
        assert (out / "dataset.json").is_file() and (out / "index.parquet").is_file() and any(out.rglob("*.mcap"))
