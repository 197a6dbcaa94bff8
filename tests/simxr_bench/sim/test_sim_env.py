"""The simulation environment: references, reset, step, readout, success rules, batching."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from simxr_bench.sim.batched import BatchedEnv
from simxr_bench.sim.env import HumanoidEnv
from simxr_bench.sim.feet import flatten_stance_feet, sole_positions
from simxr_bench.sim.floor import fit_floor, level_floor
from simxr_bench.sim.reference import ReferenceMotion
from simxr_bench.sim.success import Termination
from simxr_data.builtin.generator import generate_clip
from simxr_data.errors import InputError
from simxr_data.importers.bvh_retarget import import_bvh_clip
from simxr_data.skeleton import EVAL_JOINTS, JOINT_INDEX


@pytest.fixture(scope="module")
def env() -> HumanoidEnv:
    return HumanoidEnv()


@pytest.fixture(scope="module")
def walk_clip():
    return generate_clip("walk", seed=2, duration=3.0)


@pytest.fixture(scope="module")
def walk(env, walk_clip) -> ReferenceMotion:
    return env.reference_for(walk_clip, "walk")


def test_reset_matches_reference_within_1mm(env, walk):
    for frame in (0, 17, walk.num_frames - 2):
        state = env.reset(walk, frame)
        err = np.linalg.norm(state.body_pos - walk.body_pos[frame], axis=-1)
        assert err.max() < 1e-3
        assert np.allclose(state.body_rot, walk.body_rot[frame], atol=1e-9)
        assert np.allclose(state.body_linvel, walk.body_linvel[frame], atol=1e-9)
        assert np.allclose(state.qvel, walk.qvel[frame])


def test_reset_on_a_cmu_frame(env, cmu_dir):
    clip = import_bvh_clip(cmu_dir / "07_01.bvh")
    ref = env.reference_for(clip, "07_01")
    state = env.reset(ref, 30)
    assert np.linalg.norm(state.body_pos - ref.body_pos[30], axis=-1).max() < 1e-3


def test_bad_references_give_clear_errors(env, walk_clip):
    quats = walk_clip.local_quats.copy()
    quats[5, 3, 0] = np.nan
    with pytest.raises(InputError, match="NaN or infinite values at 1 frame"):
        ReferenceMotion.from_arrays(walk_clip.root_translation, quats, name="broken")
    with pytest.raises(InputError, match="at least two"):
        env.reference_for(walk_clip.slice(0, 1), "single")
    with pytest.raises(InputError, match="resample"):
        ReferenceMotion.from_arrays(walk_clip.root_translation, walk_clip.local_quats, fps=60.0)
    with pytest.raises(InputError, match="expected root"):
        ReferenceMotion.from_arrays(walk_clip.root_translation[:, :2], walk_clip.local_quats)


def test_step_readout_and_headset(env, walk):
    env.reset(walk, 0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(68))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full(69, np.nan))
    res = env.step(walk.qpos[1, 7:])
    assert res.frame == 1 and not res.done
    s = res.state
    assert s.body_pos.shape == (24, 3) and s.body_rot.shape == (24, 3, 3)
    assert s.body_linvel.shape == (24, 3) and s.body_angvel.shape == (24, 3)
    head = JOINT_INDEX["Head"]
    T = env.headset_pose()
    assert np.allclose(T[:3, 3], s.body_pos[head] + s.body_rot[head] @ env.T_head_headset[:3, 3])
    assert res.check.head_distance == pytest.approx(np.linalg.norm(T[:3, 3] - walk.headset[1, :3, 3]))
    # the state's linear velocity of the Pelvis is MuJoCo's free-joint velocity
    assert np.allclose(s.body_linvel[0], s.qvel[:3], atol=1e-9)


def test_step_is_mj_step_x15_exactly(env, walk):
    """env.step's split substeps (mj_step2 ... mj_step1) are the arithmetic of
    mj_step x 15 and a readout of the new positions and velocities."""
    from simxr_bench.sim.state import read_state
    from simxr_bench.teachers.tracking import TrackingController

    teacher = TrackingController(env.humanoid)
    m = env.model
    d = mujoco.MjData(m)
    state = env.reset(walk, 0)
    d.qpos[:], d.qvel[:], d.ctrl[:] = walk.qpos[0], walk.qvel[0], walk.qpos[0, 7:]
    mujoco.mj_forward(m, d)
    for t in range(40):
        action = teacher.act(state, walk.frame(t + 1))
        state = env.step(action.pd_targets, action.residual).state
        d.ctrl[:] = action.pd_targets
        d.qfrc_applied[:6] = action.residual
        mujoco.mj_step(m, d, 15)
        for stage in (mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_comVel):
            stage(m, d)
        expected = read_state(m, d)
        np.testing.assert_array_equal(state.qpos, expected.qpos)
        np.testing.assert_array_equal(state.qvel, expected.qvel)
        np.testing.assert_array_equal(state.body_pos, expected.body_pos)
        np.testing.assert_array_equal(state.body_rot, expected.body_rot)
    assert env.contact_force() >= 0.0


def test_fast_readout_and_check_equal_the_plain_formulas_to_the_bit(env, walk):
    """The readout's body velocities (v_com + omega x r) and the step check (headset
    through T_world_head @ T_head_headset, mean body distance) are computed with
    fewer array operations than the plain formulas; the numbers are the same."""
    from simxr_bench.sim.state import read_state
    from simxr_bench.sim.success import _PHC_INDEX

    env.reset(walk, 0)
    for t in range(5):
        res = env.step(walk.qpos[t + 1, 7:])
        m, d, s = env.model, env.data, res.state
        expected = read_state(m, d)  # the same data read again
        r = d.xpos[1:] - d.subtree_com[m.body_rootid[1]]
        np.testing.assert_array_equal(s.body_linvel, d.cvel[1:, 3:] + np.cross(d.cvel[1:, :3], r))
        np.testing.assert_array_equal(s.body_linvel, expected.body_linvel)
        headset = (s.head_pose() @ env.T_head_headset)[:3, 3] - walk.headset[t + 1, :3, 3]
        assert res.check.head_distance == float(np.sqrt(headset @ headset))
        diff = s.body_pos - walk.body_pos[t + 1]
        assert res.check.mean_body_distance == float(np.sqrt((diff * diff).sum(-1))[_PHC_INDEX].mean())


def test_success_rules_and_termination(env, walk):
    env.termination = Termination("simxr")
    env.reset(walk, 0)
    ref = walk.body_pos[3]
    far = env.tracker.check(ref + np.array([0.6, 0, 0]), ref, walk.headset[3, :3, 3] + 0.6, walk.headset[3, :3, 3])
    assert not far.simxr_ok and not far.phc_ok
    arms_only = ref.copy()
    arms_only[[JOINT_INDEX[n] for n in ("L_Hand", "R_Hand", "L_Toe", "R_Toe")]] += 2.0
    near = env.tracker.check(arms_only, ref, walk.headset[3, :3, 3], walk.headset[3, :3, 3])
    assert near.simxr_ok and near.phc_ok  # hands and toes are not among PHC's 20 bodies
    # a limp humanoid (all PD targets zero: T-pose) falls and the episode stops
    res = None
    for _ in range(walk.num_frames - 1):
        res = env.step(np.zeros(69))
        if res.done:
            break
    env.termination = Termination("none")
    assert res.terminated and not env.tracker.simxr_success


def test_floor_levelling_removes_a_tilt():
    walk_clip = generate_clip("walk", seed=2, duration=8.0)  # a few metres: the slope is well defined
    travel = walk_clip.root_translation[-1] - walk_clip.root_translation[0]
    axis = np.cross([0.0, 0.0, 1.0], [travel[0], travel[1], 0.0])  # horizontal, across the walk
    tilt = Rotation.from_rotvec(axis / np.linalg.norm(axis) * np.radians(1.5))
    quats = walk_clip.local_quats.copy()
    quats[:, 0] = (tilt * Rotation.from_quat(quats[:, 0])).as_quat()
    tilted = replace(walk_clip, root_translation=tilt.apply(walk_clip.root_translation), local_quats=quats)
    assert fit_floor(tilted).tilt_deg == pytest.approx(1.5, abs=0.3)
    level, _ = level_floor(tilted)
    assert fit_floor(level).tilt_deg < 0.3 and abs(fit_floor(level).height) < 0.005


def test_flattening_feet_moves_no_evaluation_joint(walk_clip):
    rolled = walk_clip.local_quats.copy()
    roll = Rotation.from_euler("x", np.radians(20))
    for side in "LR":
        j = JOINT_INDEX[f"{side}_Ankle"]
        rolled[:, j] = (Rotation.from_quat(rolled[:, j]) * roll).as_quat()
    clip = replace(walk_clip, local_quats=rolled)
    flat = flatten_stance_feet(clip)
    p0, p1 = clip.joint_positions(), flat.joint_positions()
    assert np.allclose(p0[:, list(EVAL_JOINTS)], p1[:, list(EVAL_JOINTS)], atol=1e-9)
    _, rot = flat.global_transforms()
    pos = flat.joint_positions()
    standing = sole_positions(flat.skeleton, pos, rot)[:, :2, 2].max(axis=1) < 0.02  # left foot down
    tilt = np.degrees(np.arccos(np.clip(rot[standing, JOINT_INDEX["L_Ankle"], 2, 2], -1, 1)))
    assert standing.any() and tilt.max() < 2.0


def test_batched_env_matches_single_envs(walk, walk_clip):
    clips = {"walk": walk_clip}
    single = HumanoidEnv()
    single.reset(walk, 4)
    actions = np.stack([walk.qpos[5 + k, 7:] for k in range(3)])
    for a in actions:
        expected = single.step(a).state.body_pos
    for workers in (0, 2):
        with BatchedEnv(2, workers=workers) as benv:
            benv.set_clips(clips)
            step = benv.reset([0, 1], ["walk", "walk"], [4, 0])
            assert step.state.body_pos.shape == (2, 24, 3)
            for a in actions:
                step = benv.step(np.stack([a, walk.qpos[1, 7:]]))
            assert np.allclose(step.state.body_pos[0], expected, atol=1e-12)  # deterministic physics
            assert list(step.frame) == [7, 3] and not step.done.any()
            assert np.allclose(step.ref.body_pos[0], walk.body_pos[7])
            assert np.allclose(step.ref_next.body_pos[0], walk.body_pos[8])


def test_plan_keeps_the_speed_of_a_clip_that_starts_in_motion(env, cmu_dir):
    """The plan's low-pass extends the ends by reflection: a clip cut mid-run starts at the
    run's speed (repeating the end frames would start the body at a fraction of it)."""
    from simxr_bench.sim.tracking_plan import smooth

    ramp = np.linspace(0.0, 1.0, 12)[:, None] * np.array([[2.0, -1.0, 0.5]])
    assert np.allclose(smooth(ramp, 1.0), ramp)  # a constant velocity survives, ends included
    ref = env.reference_for(import_bvh_clip(cmu_dir / "09_05.bvh"), "09_05 run")
    speed = np.linalg.norm(ref.qvel[:, :2], axis=1)
    assert speed[0] > 0.8 * np.median(speed)
    assert np.abs(ref.qacc[1:4, :2]).max() < 15.0  # m/s^2: no catch-up acceleration at the start
