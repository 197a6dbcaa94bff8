"""Simulated states made for the features' invariance tests."""

from __future__ import annotations

import numpy as np

from simxr_bench.sim.state import SimState


def turned_bodies(state: SimState, R: np.ndarray) -> SimState:
    """``state`` with its bodies' poses and velocities turned by ``R`` [3, 3] about the world
    origin (``qpos``/``qvel`` kept: only what the features read from the bodies moves)."""
    return SimState(
        state.qpos,
        state.qvel,
        state.body_pos @ R.T,
        R @ state.body_rot,
        state.body_linvel @ R.T,
        state.body_angvel @ R.T,
    )
