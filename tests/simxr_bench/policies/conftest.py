"""What the methods' tests share: the small rendered dataset as a sensor stream."""

from __future__ import annotations

import pytest

from simxr_bench.sensors import SensorStream


@pytest.fixture(scope="module")
def stream(quest_dir) -> SensorStream:
    """The conftest's quest2 dataset bound to the simulator (one per test module)."""
    return SensorStream(quest_dir)
