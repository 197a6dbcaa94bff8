"""Policy inputs: PHC's proprioception and imitation goal, SimXR's headset feature.

All features are heading-normalised (as in ZhengyiLuo/PHC): the
heading is the yaw of the simulated Pelvis's x axis, and every world vector
or rotation is expressed in the frame rotated by that yaw about z ("local").
So a rotation of the whole world about z and a horizontal translation leave
every feature unchanged. Rotations enter as 6D (the first two columns of the
rotation matrix, Zhou et al.). Arrays may carry leading batch dimensions.

* :func:`proprioception` (358): root height (1); positions of bodies 1..23
  minus the root (69); body rotations (24 x 6); linear (24 x 3) and angular
  (24 x 3) body velocities.
* :func:`imitation_goal` (576 = 24 x 24), per body, for the next reference
  frame: position difference ref - sim (3), rotation difference
  R_ref R_sim^T in 6D (6), linear (3) and angular (3) velocity differences,
  the reference position relative to the simulated root (3) and the
  reference rotation (6).
* :func:`headset_feature` (9): rotation difference R_headset R_sim^T (6D) and
  position difference headset - simulated headset (3), the simulated
  headset being the simulated Head through the rig mount (the paper's form).
* :func:`headset_tracking_feature` (24): PHC's per-body goal restricted to the
  headset, as SimXR's code feeds its student: position difference (3),
  rotation difference (6D), linear (3) and angular (3) velocity differences,
  the measured headset relative to the simulated root (3) and its rotation (6D).
"""

from __future__ import annotations

import numpy as np

from simxr_data.skeleton import NUM_JOINTS

PROPRIO_DIM = 1 + 3 * (NUM_JOINTS - 1) + 6 * NUM_JOINTS + 3 * NUM_JOINTS + 3 * NUM_JOINTS  # 358
GOAL_DIM = 24 * NUM_JOINTS  # 576
HEADSET_DIM = 9
HEADSET_TRACKING_DIM = 24
OBS_DIM = PROPRIO_DIM + GOAL_DIM  # 934


def heading(root_rot: np.ndarray) -> np.ndarray:
    """Yaw (rad) of the root's x axis, [...] from rotations [..., 3, 3]."""
    return np.arctan2(root_rot[..., 1, 0], root_rot[..., 0, 0])


def heading_inverse(root_rot: np.ndarray) -> np.ndarray:
    """R_z(-heading) [..., 3, 3]: world -> heading-local."""
    yaw = heading(root_rot)
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.zeros((*yaw.shape, 3, 3))
    out[..., 0, 0], out[..., 0, 1] = c, s
    out[..., 1, 0], out[..., 1, 1] = -s, c
    out[..., 2, 2] = 1.0
    return out


def rot6d(rot: np.ndarray) -> np.ndarray:
    """6D rotation [..., 6]: the first two columns of [..., 3, 3], column after column."""
    return np.concatenate([rot[..., :, 0], rot[..., :, 1]], axis=-1)


def _vec(H: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v [..., J, 3] by H [..., 3, 3]."""
    return np.einsum("...ij,...kj->...ki", H, v)


def _rot(H: np.ndarray, R: np.ndarray) -> np.ndarray:
    """H R for rotations R [..., J, 3, 3]."""
    return np.einsum("...ij,...kjl->...kil", H, R)


def proprioception(
    body_pos: np.ndarray, body_rot: np.ndarray, body_linvel: np.ndarray, body_angvel: np.ndarray
) -> np.ndarray:
    """PHC's self observation [..., 358] from a state's body arrays ([..., 24, 3] and [..., 24, 3, 3])."""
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
    return np.concatenate(parts, axis=-1)


def imitation_goal(
    sim_pos: np.ndarray,
    sim_rot: np.ndarray,
    sim_linvel: np.ndarray,
    sim_angvel: np.ndarray,
    ref_pos: np.ndarray,
    ref_rot: np.ndarray,
    ref_linvel: np.ndarray,
    ref_angvel: np.ndarray,
) -> np.ndarray:
    """PHC's imitation goal [..., 576] (module doc); body arrays as in :func:`proprioception`."""
    H = heading_inverse(sim_rot[..., 0, :, :])
    Ht = np.swapaxes(H, -1, -2)
    batch = sim_pos.shape[:-2]
    diff_rot = np.einsum("...kij,...klj->...kil", ref_rot, sim_rot)  # R_ref R_sim^T
    local_diff = np.einsum("...ij,...kjl,...lm->...kim", H, diff_rot, Ht)
    per_body = np.concatenate(
        [
            _vec(H, ref_pos - sim_pos),
            rot6d(local_diff),
            _vec(H, ref_linvel - sim_linvel),
            _vec(H, ref_angvel - sim_angvel),
            _vec(H, ref_pos - sim_pos[..., :1, :]),
            rot6d(_rot(H, ref_rot)),
        ],
        axis=-1,
    )  # [..., 24, 24]
    return per_body.reshape(*batch, -1)


def headset_feature(sim_root_rot: np.ndarray, sim_headset: np.ndarray, headset: np.ndarray) -> np.ndarray:
    """SimXR's headset feature [..., 9] from the simulated root rotation [..., 3, 3], the
    simulated headset pose and the measured headset pose (both [..., 4, 4], world)."""
    H = heading_inverse(sim_root_rot)
    Ht = np.swapaxes(H, -1, -2)
    diff = headset[..., :3, :3] @ np.swapaxes(sim_headset[..., :3, :3], -1, -2)
    rot = rot6d(H @ diff @ Ht)
    pos = np.einsum("...ij,...j->...i", H, headset[..., :3, 3] - sim_headset[..., :3, 3])
    return np.concatenate([rot, pos], axis=-1)


def headset_tracking_feature(
    sim_root_pos: np.ndarray,
    sim_root_rot: np.ndarray,
    sim_headset: np.ndarray,
    sim_headset_velocity: np.ndarray,
    headset: np.ndarray,
    headset_velocity: np.ndarray,
) -> np.ndarray:
    """SimXR's code form of the headset feature [..., 24] (module doc).

    ``sim_root_pos`` [..., 3] and ``sim_root_rot`` [..., 3, 3]: the simulated Pelvis;
    ``sim_headset`` / ``headset`` [..., 4, 4]: simulated and measured T_world_headset;
    ``*_velocity`` [..., 6]: linear (m/s) then angular (rad/s) velocity, world axes."""
    H = heading_inverse(sim_root_rot)
    Ht = np.swapaxes(H, -1, -2)
    R, R_sim = headset[..., :3, :3], sim_headset[..., :3, :3]
    p, p_sim = headset[..., :3, 3], sim_headset[..., :3, 3]

    def local(v: np.ndarray) -> np.ndarray:
        return np.einsum("...ij,...j->...i", H, v)

    parts = [
        local(p - p_sim),
        rot6d(H @ (R @ np.swapaxes(R_sim, -1, -2)) @ Ht),
        local(headset_velocity[..., :3] - sim_headset_velocity[..., :3]),
        local(headset_velocity[..., 3:] - sim_headset_velocity[..., 3:]),
        local(p - sim_root_pos),
        rot6d(H @ R),
    ]
    return np.concatenate(parts, axis=-1)


def imitation_observation(state, ref) -> np.ndarray:
    """[..., 934]: proprioception of ``state`` (a SimState) and the goal towards ``ref``
    (a TargetFrame or any object with body_pos, body_rot, body_linvel, body_angvel)."""
    proprio = proprioception(state.body_pos, state.body_rot, state.body_linvel, state.body_angvel)
    goal = imitation_goal(
        state.body_pos,
        state.body_rot,
        state.body_linvel,
        state.body_angvel,
        ref.body_pos,
        ref.body_rot,
        ref.body_linvel,
        ref.body_angvel,
    )
    return np.concatenate([proprio, goal], axis=-1)
