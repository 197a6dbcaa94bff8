"""MuJoCo Warp (simxr_bench.sim.warp_physics) against MuJoCo C: the same model (Newton, sparse
Jacobian), the same reset, 30 control steps (450 physics steps) of the same PD targets. Runs on
the CPU here (Warp compiles its kernels for it; the first run of a new model takes tens of
seconds, then they are cached)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

pytest.importorskip("mujoco_warp")

from simxr_bench.sim.humanoid import Humanoid
from simxr_bench.sim.spec import SUBSTEPS
from simxr_bench.sim.warp_physics import WarpHumanoids, warp_spec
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
    env = HumanoidEnv(Humanoid.build(None, warp_spec()), rig=None)
    ref = env.reference_for(clip, "walk")
    starts = [0, 10, 20]
    qpos0 = np.stack([ref.qpos[f] for f in starts])
    qvel0 = np.stack([ref.qvel[f] for f in starts])
    m = env.humanoid.model
    worlds = WarpHumanoids(len(starts), device="cpu")
    worlds.reset(qpos0, qvel0)
    datas = []
    for k in range(len(starts)):
        d = mujoco.MjData(m)
        d.qpos[:], d.qvel[:] = qpos0[k], qvel0[k]
        mujoco.mj_forward(m, d)
        datas.append(d)
    root, hinge = 0.0, 0.0
    for t in range(STEPS):
        ctrl = np.stack([ref.qpos[f + t + 1, 7:] for f in starts])
        worlds.control_step(ctrl)
        for k, d in enumerate(datas):
            d.ctrl[:] = ctrl[k]
            mujoco.mj_step(m, d, SUBSTEPS)
        qpos, _ = worlds.state()
        c = np.stack([d.qpos for d in datas])
        root = max(root, float(np.abs(qpos[:, :3] - c[:, :3]).max()))
        hinge = max(hinge, float(np.abs(qpos[:, 7:] - c[:, 7:]).max()))
    assert root < ROOT_TOLERANCE_M and hinge < HINGE_TOLERANCE_RAD, (root, hinge)
    assert all(d.qpos[2] > 0.6 for d in datas)  # they walked, not fell: the comparison means something


def test_bad_shapes_are_refused():
    worlds = WarpHumanoids(2, device="cpu")
    with pytest.raises(ValueError, match="ctrl must be"):
        worlds.control_step(np.zeros((3, 69)))
    with pytest.raises(ValueError, match="qpos must be"):
        worlds.reset(np.zeros((2, 5)), np.zeros((2, 75)))
