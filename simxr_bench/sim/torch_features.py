"""The imitation task's features and reward in torch, for GPU-resident training.

The same arithmetic, feature order and units as :mod:`simxr_bench.sim.features` (PHC's
358-d proprioception, 576-d imitation goal, 934-d observation) and
:mod:`simxr_bench.teachers.ppo.reward` (PHC's imitation reward), written in torch so a
batched environment that keeps its state on the GPU computes them without leaving the
device. Frames and units are as in :mod:`simxr_bench.sim.features`: body arrays in world
axes (positions in m, velocities in m/s and rad/s, rotations as [..., 24, 3, 3] matrices),
features heading-normalised about the simulated Pelvis. Any leading batch dimensions, any
device and floating dtype; no Python loops over the batch.
"""

from __future__ import annotations

import torch
from torch import Tensor

# Equals simxr_bench.teachers.ppo.reward.POWER_WEIGHT (per W); not imported, so sim/ does not depend on teachers/.
POWER_WEIGHT = 1e-5


def heading(root_rot: Tensor) -> Tensor:
    """Yaw (rad) of the root's x axis, [...] from rotations [..., 3, 3]."""
    return torch.atan2(root_rot[..., 1, 0], root_rot[..., 0, 0])


def heading_inverse(root_rot: Tensor) -> Tensor:
    """R_z(-heading) [..., 3, 3]: world -> heading-local."""
    yaw = heading(root_rot)
    c, s = torch.cos(yaw), torch.sin(yaw)
    zero, one = torch.zeros_like(yaw), torch.ones_like(yaw)
    rows = [torch.stack([c, s, zero], -1), torch.stack([-s, c, zero], -1), torch.stack([zero, zero, one], -1)]
    return torch.stack(rows, -2)


def rot6d(rot: Tensor) -> Tensor:
    """6D rotation [..., 6]: the first two columns of [..., 3, 3], column after column."""
    return torch.cat([rot[..., :, 0], rot[..., :, 1]], dim=-1)


def _vec(H: Tensor, v: Tensor) -> Tensor:
    """Rotate vectors v [..., J, 3] by H [..., 3, 3]."""
    return torch.einsum("...ij,...kj->...ki", H, v)


def _rot(H: Tensor, R: Tensor) -> Tensor:
    """H R for rotations R [..., J, 3, 3]."""
    return torch.einsum("...ij,...kjl->...kil", H, R)


def proprioception(body_pos: Tensor, body_rot: Tensor, body_linvel: Tensor, body_angvel: Tensor) -> Tensor:
    """PHC's self observation [..., 358] from body arrays ([..., 24, 3] and [..., 24, 3, 3])."""
    H = heading_inverse(body_rot[..., 0, :, :])
    root = body_pos[..., :1, :]
    batch = body_pos.shape[:-2]
    parts = [
        body_pos[..., 0, 2:3],
        _vec(H, body_pos[..., 1:, :] - root).reshape(*batch, -1),
        rot6d(_rot(H, body_rot)).reshape(*batch, -1),
        _vec(H, body_linvel).reshape(*batch, -1),
        _vec(H, body_angvel).reshape(*batch, -1),
    ]
    return torch.cat(parts, dim=-1)


def imitation_goal(
    sim_pos: Tensor,
    sim_rot: Tensor,
    sim_linvel: Tensor,
    sim_angvel: Tensor,
    ref_pos: Tensor,
    ref_rot: Tensor,
    ref_linvel: Tensor,
    ref_angvel: Tensor,
) -> Tensor:
    """PHC's imitation goal [..., 576] (as in :mod:`simxr_bench.sim.features`)."""
    H = heading_inverse(sim_rot[..., 0, :, :])
    Ht = H.transpose(-1, -2)
    batch = sim_pos.shape[:-2]
    diff_rot = torch.einsum("...kij,...klj->...kil", ref_rot, sim_rot)  # R_ref R_sim^T
    local_diff = torch.einsum("...ij,...kjl,...lm->...kim", H, diff_rot, Ht)
    per_body = torch.cat(
        [
            _vec(H, ref_pos - sim_pos),
            rot6d(local_diff),
            _vec(H, ref_linvel - sim_linvel),
            _vec(H, ref_angvel - sim_angvel),
            _vec(H, ref_pos - sim_pos[..., :1, :]),
            rot6d(_rot(H, ref_rot)),
        ],
        dim=-1,
    )  # [..., 24, 24]
    return per_body.reshape(*batch, -1)


def imitation_observation(
    sim_pos: Tensor,
    sim_rot: Tensor,
    sim_linvel: Tensor,
    sim_angvel: Tensor,
    ref_pos: Tensor,
    ref_rot: Tensor,
    ref_linvel: Tensor,
    ref_angvel: Tensor,
) -> Tensor:
    """[..., 934]: proprioception of the simulated bodies, then the goal towards the reference."""
    proprio = proprioception(sim_pos, sim_rot, sim_linvel, sim_angvel)
    goal = imitation_goal(sim_pos, sim_rot, sim_linvel, sim_angvel, ref_pos, ref_rot, ref_linvel, ref_angvel)
    return torch.cat([proprio, goal], dim=-1)


def imitation_reward(
    sim_pos: Tensor,
    sim_rot: Tensor,
    sim_linvel: Tensor,
    sim_angvel: Tensor,
    ref_pos: Tensor,
    ref_rot: Tensor,
    ref_linvel: Tensor,
    ref_angvel: Tensor,
    power: Tensor | None = None,
    power_weight: float = POWER_WEIGHT,
) -> Tensor:
    """PHC's imitation reward [...] (as in :mod:`simxr_bench.teachers.ppo.reward`);
    ``power`` [...] is the actuators' mechanical power (W), ``power_weight`` its weight per W."""
    dp = ((ref_pos - sim_pos) ** 2).sum(-1).mean(-1)
    rel = torch.einsum("...kij,...klj->...kil", ref_rot, sim_rot)
    cos = ((torch.diagonal(rel, dim1=-2, dim2=-1).sum(-1) - 1.0) / 2.0).clamp(-1.0, 1.0)
    dth = (torch.arccos(cos) ** 2).mean(-1)
    dv = ((ref_linvel - sim_linvel) ** 2).sum(-1).mean(-1)
    dw = ((ref_angvel - sim_angvel) ** 2).sum(-1).mean(-1)
    r = (
        0.5 * torch.exp(-100.0 * dp)
        + 0.3 * torch.exp(-10.0 * dth)
        + 0.1 * torch.exp(-0.1 * dv)
        + 0.1 * torch.exp(-0.1 * dw)
    )
    if power is not None:
        r = r - power_weight * power
    return r
