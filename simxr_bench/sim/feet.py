"""Put feet that stand on the floor flat on it.

Retargeted mocap often leaves a standing foot rolled or pitched against the
floor: in the CMU clips (mocap.cs.cmu.edu) the retargeted feet are rolled by
15-30 deg throughout (the BVH foot twist does not map onto SMPL's foot), so a
simulated box foot would stand on one edge and could not balance. Rotating a
foot about its ankle joint moves no joint but the toe, so it leaves the
evaluation joints (ankles included) exactly where the reference has them.

Per frame and side, with the foot's sole height s (ankle height minus the
depth of the humanoid's sole, :func:`~simxr_bench.sim.mjcf.sole_depths`):

* roll (about the foot's forward axis) is removed with weight
  w = ramp(s; 3 cm -> 10 cm) (1 on the floor, 0 in the air);
* pitch (about the foot's lateral axis) is removed too with weight w times
  ramp(max(heel, toe tip); 2 cm -> 5 cm), so a foot rolling onto its toes
  keeps its pitch;
* the toe segment is flattened likewise when its tip is on the floor, and
  otherwise keeps its rotation relative to the foot.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from simxr_data.motion import MotionClip
from simxr_data.skeleton import ANKLE_HEIGHT, JOINT_INDEX, PARENTS, Skeleton

from .mjcf import sole_depths

ROLL_RAMP = (0.03, 0.10)  # m, sole height: full correction below, none above
PITCH_RAMP = (0.02, 0.05)  # m, higher of heel and toe tip


def _ramp(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """1 below lo, 0 above hi, smooth (cubic) between."""
    s = np.clip((hi - x) / (hi - lo), 0.0, 1.0)
    return s * s * (3 - 2 * s)


def _flatten(rot: np.ndarray, roll_w: np.ndarray, pitch_w: np.ndarray) -> np.ndarray:
    """Global rotations [T, 3, 3] with roll and pitch removed by the given weights."""
    y_z = rot[:, 2, 1]
    z_z = rot[:, 2, 2]
    phi = np.arctan2(-y_z, z_z) * roll_w  # about the local x axis
    out = rot @ Rotation.from_rotvec(phi[:, None] * np.array([1.0, 0.0, 0.0])).as_matrix()
    theta = np.arctan2(out[:, 2, 0], out[:, 2, 2]) * pitch_w  # about the local y axis
    return out @ Rotation.from_rotvec(theta[:, None] * np.array([0.0, 1.0, 0.0])).as_matrix()


def sole_positions(skeleton: Skeleton, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """World positions [..., 4, 3] of the humanoid's heel and toe-tip points (L heel,
    L tip, R heel, R tip): the skeleton's sole points moved down to the humanoid's
    soles (:func:`~simxr_bench.sim.mjcf.sole_depths`)."""
    joints, points = skeleton.sole_points_local()
    depth = sole_depths(skeleton)
    points = points.copy()
    for k, side in enumerate("LR"):
        points[2 * k : 2 * k + 2, 2] -= depth[side] - ANKLE_HEIGHT
    return pos[..., joints, :] + np.einsum("...kij,kj->...ki", rot[..., joints, :, :], points)


def flatten_stance_feet(clip: MotionClip) -> MotionClip:
    """The clip with feet on the floor laid flat (module doc); other joints unchanged."""
    pos, rot = clip.global_transforms()
    soles = sole_positions(clip.skeleton, pos, rot)  # L heel, L tip, R heel, R tip
    depth = sole_depths(clip.skeleton)
    rot = rot.copy()
    for k, side in enumerate("LR"):
        ankle, toe = JOINT_INDEX[f"{side}_Ankle"], JOINT_INDEX[f"{side}_Toe"]
        heel_z, tip_z = soles[:, 2 * k, 2], soles[:, 2 * k + 1, 2]
        w = _ramp(pos[:, ankle, 2] - depth[side], *ROLL_RAMP)
        wp = w * _ramp(np.maximum(heel_z, tip_z), *PITCH_RAMP)
        toe_local = np.swapaxes(rot[:, ankle], -1, -2) @ rot[:, toe]
        rot[:, ankle] = _flatten(rot[:, ankle], w, wp)
        follow = rot[:, ankle] @ toe_local
        wt = _ramp(tip_z, *PITCH_RAMP)
        rot[:, toe] = _flatten(follow, wt, wt)
    local = clip.skeleton.global_to_local(rot)
    quats = clip.local_quats.copy()
    for side in "LR":
        for name in ("Ankle", "Toe"):
            j = JOINT_INDEX[f"{side}_{name}"]
            quats[:, j] = Rotation.from_matrix(local[:, j]).as_quat()
    assert all(PARENTS[JOINT_INDEX[f"{s}_Toe"]] == JOINT_INDEX[f"{s}_Ankle"] for s in "LR")
    return replace(clip, local_quats=quats)
