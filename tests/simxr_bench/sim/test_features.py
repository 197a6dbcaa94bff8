"""PHC's proprioception and imitation goal, SimXR's headset feature: sizes and invariances."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from simxr_bench.sim.env import HumanoidEnv
from simxr_bench.sim.features import (
    GOAL_DIM,
    HEADSET_DIM,
    OBS_DIM,
    PROPRIO_DIM,
    heading,
    headset_feature,
    imitation_goal,
    imitation_observation,
    proprioception,
    rot6d,
)
from simxr_bench.sim.state import SimState
from simxr_data.builtin.generator import generate_clip
from tests.simxr_bench.sim.states import turned_bodies


@pytest.fixture(scope="module")
def pair():
    """A simulated state some steps into a clip, and the reference frame after it."""
    env = HumanoidEnv()
    ref = env.reference_for(generate_clip("wave", seed=1, duration=3.0), "wave")
    env.reset(ref, 5)
    for t in range(6, 12):
        env.step(ref.qpos[t, 7:] + 0.05)  # a little off the reference
    return env, env.state, ref.frame(env.frame + 1)


def _move_world(yaw: float, shift: np.ndarray):
    R = Rotation.from_euler("z", yaw).as_matrix()

    def pos(p):
        return p @ R.T + shift

    def vec(v):
        return v @ R.T

    def rot(m):
        return R @ m

    return pos, vec, rot


def _moved_state(s: SimState, yaw: float, shift: np.ndarray) -> SimState:
    pos, vec, rot = _move_world(yaw, shift)
    return SimState(s.qpos, s.qvel, pos(s.body_pos), rot(s.body_rot), vec(s.body_linvel), vec(s.body_angvel))


def test_dimensions(pair):
    env, state, ref = pair
    assert (PROPRIO_DIM, GOAL_DIM, OBS_DIM, HEADSET_DIM) == (358, 576, 934, 9)
    obs = imitation_observation(state, ref)
    assert obs.shape == (934,) and np.all(np.isfinite(obs))
    batch = SimState.stack([state, state, state])
    assert proprioception(batch.body_pos, batch.body_rot, batch.body_linvel, batch.body_angvel).shape == (3, 358)
    hf = headset_feature(state.body_rot[0], env.headset_pose(), ref.headset)
    assert hf.shape == (9,)


@pytest.mark.parametrize("yaw, shift", [(0.7, (3.0, -2.0, 0.0)), (-2.5, (-10.0, 4.0, 0.0)), (np.pi, (0.0, 0.0, 0.0))])
def test_invariant_to_world_yaw_and_horizontal_shift(pair, yaw, shift):
    env, state, ref = pair
    shift = np.asarray(shift)
    obs = imitation_observation(state, ref)
    moved = _moved_state(state, yaw, shift)
    pos, vec, rot = _move_world(yaw, shift)
    ref_moved = type(ref)(
        ref.index,
        ref.qpos,
        ref.qvel,
        ref.qacc,
        ref.plan_qpos,
        pos(ref.body_pos),
        rot(ref.body_rot),
        vec(ref.body_linvel),
        vec(ref.body_angvel),
    )
    assert np.allclose(imitation_observation(moved, ref_moved), obs, atol=1e-9)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
    T[:3, 3] = shift
    hf = headset_feature(state.body_rot[0], env.headset_pose(), ref.headset)
    hf_moved = headset_feature(moved.body_rot[0], T @ env.headset_pose(), T @ ref.headset)
    assert np.allclose(hf, hf_moved, atol=1e-9)
    # ... but not to a tilt of the world: features are heading-local, not fully local
    tilt = Rotation.from_euler("x", 0.5).as_matrix()
    tilted = turned_bodies(state, tilt)
    p0 = proprioception(state.body_pos, state.body_rot, state.body_linvel, state.body_angvel)
    p1 = proprioception(tilted.body_pos, tilted.body_rot, tilted.body_linvel, tilted.body_angvel)
    assert not np.allclose(p0, p1, atol=1e-3)


def test_goal_of_a_perfect_match(pair):
    _, state, _ = pair
    goal = imitation_goal(
        state.body_pos,
        state.body_rot,
        state.body_linvel,
        state.body_angvel,
        state.body_pos,
        state.body_rot,
        state.body_linvel,
        state.body_angvel,
    ).reshape(24, 24)
    assert np.allclose(goal[:, :3], 0) and np.allclose(goal[:, 9:15], 0)
    assert np.allclose(goal[:, 3:9], [1, 0, 0, 0, 1, 0])  # identity in 6D
    proprio = proprioception(state.body_pos, state.body_rot, state.body_linvel, state.body_angvel)
    assert proprio[0] == pytest.approx(state.body_pos[0, 2])
    # the root's heading-local rotation has no yaw left: its x axis lies in the x-z plane
    root6 = proprio[1 + 69 : 1 + 69 + 6]
    assert abs(root6[1]) < 1e-9


def test_heading_and_rot6d():
    R = Rotation.from_euler("zyx", [1.2, 0.3, -0.2]).as_matrix()
    assert heading(R) == pytest.approx(np.arctan2(R[1, 0], R[0, 0]))
    assert np.allclose(rot6d(np.eye(3)), [1, 0, 0, 0, 1, 0])
