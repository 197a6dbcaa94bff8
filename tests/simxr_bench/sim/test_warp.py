"""MuJoCo Warp (simxr_bench.sim.warp_physics) against MuJoCo C: the same model (Newton, sparse
Jacobian), the same reset, 30 control steps (450 physics steps) of the same PD targets. Runs on
the CPU here (Warp compiles its kernels for it; the first run of a new model takes tens of
seconds, then they are cached)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco_warp")

from simxr_bench.sim.humanoid import Humanoid
from simxr_bench.sim.warp_physics import WarpHumanoids, drift_from_mujoco_c, warp_spec
from simxr_data.builtin.generator import generate_clip

STEPS = 30
# float32 on Warp against float64 in MuJoCo C, contacts included: measured on this walk (3 worlds)
# the root drifts apart about linearly, 0.19 mm after one control step, 2.0 mm after 30; hinge angles
# stay within 0.0015 rad. The bounds leave about 2.5x of that.
ROOT_TOLERANCE_M = 0.005
HINGE_TOLERANCE_RAD = 0.005


def test_warp_matches_mujoco_c_over_30_control_steps():
    from simxr_bench.sim.env import HumanoidEnv

    clip = generate_clip("walk", seed=1, duration=2.0)
    ref = HumanoidEnv(Humanoid.build(None, warp_spec()), rig=None).reference_for(clip, "walk")
    drift = drift_from_mujoco_c(ref, [0, 10, 20], STEPS, device="cpu")
    assert drift["root_m"] < ROOT_TOLERANCE_M and drift["hinge_rad"] < HINGE_TOLERANCE_RAD, drift
    assert drift["min_root_height"] > 0.6  # they walked, not fell: the comparison means something


def test_bad_shapes_are_refused():
    worlds = WarpHumanoids(2, device="cpu")
    with pytest.raises(ValueError, match="ctrl must be"):
        worlds.control_step(np.zeros((3, 69)))
    with pytest.raises(ValueError, match="qpos must be"):
        worlds.reset(np.zeros((2, 5)), np.zeros((2, 75)))
