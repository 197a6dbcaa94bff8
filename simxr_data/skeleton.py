"""The SMPL-24 skeleton: topology, rest offsets and forward kinematics.

Conventions (stated once, used everywhere):

* World frame: right-handed, Z up, ground plane z = 0, metres.
* Rest pose: every local rotation is identity; the body then stands upright
  facing +x with its left side towards +y (the PHC / SMPLSim humanoid frame),
  arms out to the sides (T-pose).
* ``offsets[j]`` is the position of joint ``j`` in its parent's frame at rest
  (metres). ``offsets[0]`` (Pelvis) is unused: the root's position is the
  clip's root translation.
* Local rotation ``j`` rotates joint ``j``'s frame relative to its parent's
  frame; global rotation = parent's global rotation @ local rotation.
* Quaternions are (x, y, z, w), as scipy and roma use.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from scipy.spatial.transform import Rotation

JOINT_NAMES: tuple[str, ...] = (
    "Pelvis",
    "L_Hip",
    "L_Knee",
    "L_Ankle",
    "L_Toe",
    "R_Hip",
    "R_Knee",
    "R_Ankle",
    "R_Toe",
    "Torso",
    "Spine",
    "Chest",
    "Neck",
    "Head",
    "L_Thorax",
    "L_Shoulder",
    "L_Elbow",
    "L_Wrist",
    "L_Hand",
    "R_Thorax",
    "R_Shoulder",
    "R_Elbow",
    "R_Wrist",
    "R_Hand",
)
NUM_JOINTS = len(JOINT_NAMES)
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINT_NAMES)}

_PARENT_NAMES = {
    "L_Hip": "Pelvis",
    "L_Knee": "L_Hip",
    "L_Ankle": "L_Knee",
    "L_Toe": "L_Ankle",
    "R_Hip": "Pelvis",
    "R_Knee": "R_Hip",
    "R_Ankle": "R_Knee",
    "R_Toe": "R_Ankle",
    "Torso": "Pelvis",
    "Spine": "Torso",
    "Chest": "Spine",
    "Neck": "Chest",
    "Head": "Neck",
    "L_Thorax": "Chest",
    "L_Shoulder": "L_Thorax",
    "L_Elbow": "L_Shoulder",
    "L_Wrist": "L_Elbow",
    "L_Hand": "L_Wrist",
    "R_Thorax": "Chest",
    "R_Shoulder": "R_Thorax",
    "R_Elbow": "R_Shoulder",
    "R_Wrist": "R_Elbow",
    "R_Hand": "R_Wrist",
}
PARENTS: tuple[int, ...] = (-1,) + tuple(JOINT_INDEX[_PARENT_NAMES[n]] for n in JOINT_NAMES[1:])

LEFT_RIGHT_PAIRS: tuple[tuple[int, int], ...] = tuple(
    (JOINT_INDEX[n], JOINT_INDEX["R_" + n[2:]]) for n in JOINT_NAMES if n.startswith("L_")
)
# Index permutation that swaps left and right joints (for mirroring).
MIRROR_PERMUTATION: tuple[int, ...] = tuple(
    JOINT_INDEX[("R_" + n[2:]) if n.startswith("L_") else ("L_" + n[2:]) if n.startswith("R_") else n]
    for n in JOINT_NAMES
)

# The evaluation joints, in the tables' order: the head, then left and right of each limb joint.
EVAL_JOINT_NAMES: tuple[str, ...] = (
    "Head",
    *(f"{s}_{j}" for j in ("Shoulder", "Elbow", "Wrist", "Knee", "Ankle") for s in "LR"),
)
EVAL_JOINTS: tuple[int, ...] = tuple(JOINT_INDEX[n] for n in EVAL_JOINT_NAMES)

# PHC's mean-shape SMPL offsets (smpl_0_humanoid.xml). That file's frame is
# already ours (x forward, y left, z up), so no axis change is needed.
PHC_MEAN_OFFSETS = np.array(
    [
        [0.0, 0.0, 0.0],
        [-0.0068, 0.0695, -0.0914],
        [-0.0045, 0.0343, -0.3752],
        [-0.0437, -0.0136, -0.398],
        [0.1193, 0.0264, -0.0558],
        [-0.0043, -0.0677, -0.0905],
        [-0.0089, -0.0383, -0.3826],
        [-0.0423, 0.0158, -0.3984],
        [0.1233, -0.0254, -0.0481],
        [-0.0267, -0.0025, 0.109],
        [0.0011, 0.0055, 0.1352],
        [0.0254, 0.0015, 0.0529],
        [-0.0429, -0.0028, 0.2139],
        [0.0513, 0.0052, 0.065],
        [-0.0341, 0.0788, 0.1217],
        [-0.0089, 0.091, 0.0305],
        [-0.0275, 0.2596, -0.0128],
        [-0.0012, 0.2492, 0.009],
        [-0.0149, 0.084, -0.0082],
        [-0.0386, -0.0818, 0.1188],
        [-0.0091, -0.096, 0.0326],
        [-0.0214, -0.2537, -0.0133],
        [-0.0056, -0.2553, 0.0078],
        [-0.0103, -0.0846, -0.0061],
    ]
)

# Height of the ankle joint above a flat floor when standing (m). Defines the
# sole points below, which stand in for the foot mesh wherever contact matters.
ANKLE_HEIGHT = 0.08
HEEL_BACK = 0.05  # heel point behind the ankle joint (m)
TOE_TIP_AHEAD = 0.04  # toe-tip point ahead of the toe joint (m)


@dataclass(frozen=True)
class Skeleton:
    """SMPL-24 topology with one body's rest offsets (metres, see module doc)."""

    offsets: np.ndarray = field(default_factory=lambda: PHC_MEAN_OFFSETS.copy())

    def __post_init__(self) -> None:
        off = np.asarray(self.offsets, dtype=np.float64)
        if off.shape != (NUM_JOINTS, 3) or not np.all(np.isfinite(off)):
            raise ValueError(f"skeleton offsets must be finite, shape (24, 3); got {off.shape}")
        object.__setattr__(self, "offsets", off)

    names = JOINT_NAMES
    parents = PARENTS

    @property
    def bone_lengths(self) -> np.ndarray:
        """Length of each joint's offset from its parent, [24] (m; 0 for the root)."""
        return np.linalg.norm(self.offsets, axis=-1)

    def rest_positions(self) -> np.ndarray:
        """Joint positions in the rest pose with the pelvis at the origin, [24, 3]."""
        pos = np.zeros((NUM_JOINTS, 3))
        for j in range(1, NUM_JOINTS):
            pos[j] = pos[PARENTS[j]] + self.offsets[j]
        return pos

    def standing_pelvis_height(self) -> float:
        """Pelvis height (m) that puts the soles on z = 0 in the rest pose."""
        return float(-self.rest_positions()[JOINT_INDEX["L_Ankle"], 2] + ANKLE_HEIGHT)

    def sole_points_local(self) -> tuple[np.ndarray, np.ndarray]:
        """Heel and toe-tip contact points of both feet, in their joints' rest frames.

        Returns ``(joint_index[4], point[4, 3])`` for L heel, L toe tip, R heel,
        R toe tip. In the rest pose all four lie on one horizontal plane,
        ``ANKLE_HEIGHT`` below the ankles.
        """
        joints, points = [], []
        for side in ("L", "R"):
            ankle, toe = JOINT_INDEX[f"{side}_Ankle"], JOINT_INDEX[f"{side}_Toe"]
            joints += [ankle, toe]
            points += [
                [-HEEL_BACK, 0.0, -ANKLE_HEIGHT],
                [TOE_TIP_AHEAD, 0.0, -(ANKLE_HEIGHT + self.offsets[toe, 2])],
            ]
        return np.array(joints), np.array(points)

    # ---------------------------------------------------------------- numpy
    def forward_kinematics(
        self, root_translation: np.ndarray, local_quats: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Global joint positions [..., 24, 3] and rotation matrices [..., 24, 3, 3].

        ``root_translation`` [..., 3] is the Pelvis position in the world;
        ``local_quats`` [..., 24, 4] are local rotations (x, y, z, w).
        """
        local_quats = np.asarray(local_quats, dtype=np.float64)
        batch = local_quats.shape[:-2]
        local = Rotation.from_quat(local_quats.reshape(-1, 4)).as_matrix()
        return self.forward_kinematics_rotmat(root_translation, local.reshape(*batch, NUM_JOINTS, 3, 3))

    def forward_kinematics_rotmat(
        self, root_translation: np.ndarray, local_rotmats: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`forward_kinematics`, with local rotation matrices [..., 24, 3, 3]."""
        glob = np.empty_like(local_rotmats)
        pos = np.empty(local_rotmats.shape[:-1], dtype=np.float64)
        glob[..., 0, :, :] = local_rotmats[..., 0, :, :]
        pos[..., 0, :] = root_translation
        for j in range(1, NUM_JOINTS):
            p = PARENTS[j]
            glob[..., j, :, :] = glob[..., p, :, :] @ local_rotmats[..., j, :, :]
            pos[..., j, :] = pos[..., p, :] + glob[..., p, :, :] @ self.offsets[j]
        return pos, glob

    def global_to_local(self, global_rotmats: np.ndarray) -> np.ndarray:
        """Local rotation matrices from global ones (both [..., 24, 3, 3])."""
        local = np.empty_like(global_rotmats)
        local[..., 0, :, :] = global_rotmats[..., 0, :, :]
        parents = np.array(PARENTS[1:])
        local[..., 1:, :, :] = np.swapaxes(global_rotmats[..., parents, :, :], -1, -2) @ (global_rotmats[..., 1:, :, :])
        return local

    def sole_positions(self, joint_positions: np.ndarray, global_rotmats: np.ndarray) -> np.ndarray:
        """World positions of the four sole points (see :meth:`sole_points_local`), [..., 4, 3]."""
        joints, points = self.sole_points_local()
        return joint_positions[..., joints, :] + np.einsum(
            "...kij,kj->...ki", global_rotmats[..., joints, :, :], points
        )

    # ---------------------------------------------------------------- torch
    def forward_kinematics_torch(
        self, root_translation: torch.Tensor, local_rotmats: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Differentiable FK: positions [..., 24, 3], global rotmats [..., 24, 3, 3].

        ``local_rotmats`` [..., 24, 3, 3]; use :func:`roma.unitquat_to_rotmat`
        (x, y, z, w) or :func:`roma.special_gramschmidt` (6D) to get them.
        """
        offsets = torch.as_tensor(self.offsets, dtype=local_rotmats.dtype, device=local_rotmats.device)
        globs = [local_rotmats[..., 0, :, :]]
        poss = [root_translation]
        for j in range(1, NUM_JOINTS):
            p = PARENTS[j]
            poss.append(poss[p] + (globs[p] @ offsets[j].unsqueeze(-1)).squeeze(-1))
            globs.append(globs[p] @ local_rotmats[..., j, :, :])
        return torch.stack(poss, dim=-2), torch.stack(globs, dim=-3)

    def forward_kinematics_quat_torch(
        self, root_translation: torch.Tensor, local_quats: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Differentiable FK from local quaternions (x, y, z, w) [..., 24, 4]."""
        import roma  # here, not at the top: importing roma pulls in torch._dynamo (seconds)

        return self.forward_kinematics_torch(
            root_translation, roma.unitquat_to_rotmat(roma.quat_normalize(local_quats))
        )


DEFAULT_SKELETON = Skeleton()
