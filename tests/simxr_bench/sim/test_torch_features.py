"""The torch imitation features and reward equal the numpy ones, batched and unbatched, and are heading-invariant."""

from __future__ import annotations

import types

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from simxr_bench.sim import features, torch_features
from simxr_bench.teachers.ppo import reward

J = 24
KEYS = ("sim_pos", "sim_rot", "sim_linvel", "sim_angvel", "ref_pos", "ref_rot", "ref_linvel", "ref_angvel")


def _inputs(batch: tuple[int, ...], seed: int) -> dict[str, np.ndarray]:
    """Random valid body arrays; the reference near the simulation so the reward is not ~0, and a
    few reference rotations equal to the simulated ones so the angle's cos is clamped at 1."""
    rng = np.random.default_rng(seed)
    n = int(np.prod(batch)) * J
    sim_rot = Rotation.random(n, random_state=seed).as_matrix().reshape(*batch, J, 3, 3)
    delta = Rotation.from_rotvec(rng.normal(scale=0.3, size=(n, 3))).as_matrix().reshape(*batch, J, 3, 3)
    ref_rot = delta @ sim_rot
    ref_rot[..., :3, :, :] = sim_rot[..., :3, :, :]
    sim_pos = rng.normal(size=(*batch, J, 3)) + np.array([0.0, 0.0, 1.0])
    return {
        "sim_pos": sim_pos,
        "sim_rot": sim_rot,
        "sim_linvel": rng.normal(size=(*batch, J, 3)),
        "sim_angvel": rng.normal(size=(*batch, J, 3)),
        "ref_pos": sim_pos + rng.normal(scale=0.05, size=(*batch, J, 3)),
        "ref_rot": ref_rot,
        "ref_linvel": rng.normal(size=(*batch, J, 3)),
        "ref_angvel": rng.normal(size=(*batch, J, 3)),
    }


def _numpy(x: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    state = types.SimpleNamespace(
        body_pos=x["sim_pos"], body_rot=x["sim_rot"], body_linvel=x["sim_linvel"], body_angvel=x["sim_angvel"]
    )
    ref = types.SimpleNamespace(
        body_pos=x["ref_pos"], body_rot=x["ref_rot"], body_linvel=x["ref_linvel"], body_angvel=x["ref_angvel"]
    )
    sim = [x[k] for k in KEYS[:4]]
    args = [x[k] for k in KEYS]
    power = np.abs(x["sim_linvel"][..., 0, 0]) * 1e3
    return {
        "proprioception": features.proprioception(*sim),
        "imitation_goal": features.imitation_goal(*args),
        "imitation_observation": features.imitation_observation(state, ref),
        "reward": reward.imitation_reward(*args),
        "reward_power": reward.imitation_reward(*args, power=power),
    }


def _torch(x: dict[str, np.ndarray], dtype: torch.dtype) -> dict[str, np.ndarray]:
    t = {k: torch.as_tensor(v, dtype=dtype) for k, v in x.items()}
    sim = [t[k] for k in KEYS[:4]]
    args = [t[k] for k in KEYS]
    power = t["sim_linvel"][..., 0, 0].abs() * 1e3
    out = {
        "proprioception": torch_features.proprioception(*sim),
        "imitation_goal": torch_features.imitation_goal(*args),
        "imitation_observation": torch_features.imitation_observation(*args),
        "reward": torch_features.imitation_reward(*args),
        "reward_power": torch_features.imitation_reward(*args, power=power),
    }
    for v in out.values():
        assert v.dtype == dtype
    return {k: v.double().numpy() for k, v in out.items()}


@pytest.mark.parametrize("batch", [(5, 3), ()], ids=["batched", "unbatched"])
def test_float64_equals_numpy(batch):
    x = _inputs(batch, seed=3)
    expected, got = _numpy(x), _torch(x, torch.float64)
    dims = {"proprioception": 358, "imitation_goal": 576, "imitation_observation": 934}
    for name, want in expected.items():
        assert got[name].shape == want.shape == batch + ((dims[name],) if name in dims else ())
        np.testing.assert_allclose(got[name], want, rtol=0, atol=1e-10, err_msg=name)
    assert np.all(expected["reward"] > 0.1)  # the reward terms are not all vanishing
    assert not np.allclose(expected["reward"], expected["reward_power"])


def test_float32_close_to_numpy():
    x = _inputs((5, 3), seed=4)
    expected, got = _numpy(x), _torch(x, torch.float32)
    for name, want in expected.items():
        np.testing.assert_allclose(got[name], want, rtol=0, atol=1e-4, err_msg=name)


def test_power_weight_equals_teachers():
    assert torch_features.POWER_WEIGHT == reward.POWER_WEIGHT


def test_observation_invariant_to_world_yaw_and_horizontal_shift():
    x = _inputs((4,), seed=5)
    R = Rotation.from_euler("z", 1.234).as_matrix()
    shift = np.array([2.5, -1.5, 0.0])
    moved = {}
    for k, v in x.items():
        if k.endswith("_rot"):
            moved[k] = R @ v
        elif k.endswith("_pos"):
            moved[k] = v @ R.T + shift
        else:
            moved[k] = v @ R.T
    obs = torch_features.imitation_observation(*(torch.as_tensor(x[k]) for k in KEYS))
    obs_moved = torch_features.imitation_observation(*(torch.as_tensor(moved[k]) for k in KEYS))
    torch.testing.assert_close(obs_moved, obs, rtol=0, atol=1e-9)
