"""Shared fixtures. Tests read real data from ../shared when it is there."""

from __future__ import annotations

from pathlib import Path

import pytest

import simxr_bench  # noqa: F401  (sets MUJOCO_GL before a test module imports mujoco: simxr_bench.gl)

SHARED = Path(__file__).resolve().parents[2] / "shared"
CMU_DIR = SHARED / "data" / "mocap" / "cmu"


@pytest.fixture(scope="session")
def cmu_dir() -> Path:
    if not any(CMU_DIR.glob("*.bvh")):
        pytest.skip("../shared/data/mocap/cmu is not present")
    return CMU_DIR


@pytest.fixture(scope="session")
def quest_dir(tmp_path_factory) -> Path:
    """A tiny quest2 dataset of the built-in motion (3 sequences x 24 frames at 160x120),
    rendered once per session and shared by the methods' tests, which only read it."""
    from simxr_data.render import RenderConfig, render_dataset

    out = tmp_path_factory.mktemp("methods") / "quest"
    render_dataset(RenderConfig(out=out, sequences=3, frames_per_sequence=24, render_size=(160, 120), progress=False))
    return out
