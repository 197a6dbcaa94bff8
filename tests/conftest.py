"""Shared fixtures. Tests read real data from ../shared when it is there."""

from __future__ import annotations

from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[2] / "shared"
CMU_DIR = SHARED / "data" / "mocap" / "cmu"


@pytest.fixture(scope="session")
def cmu_dir() -> Path:
    if not any(CMU_DIR.glob("*.bvh")):
        pytest.skip("../shared/data/mocap/cmu is not present")
    return CMU_DIR
