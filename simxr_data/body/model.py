"""A skinned body mesh on the SMPL-24 skeleton, as plain data.

Frames and units (as everywhere, see :mod:`simxr_data.skeleton`): world frame
Z up, metres; the body faces +x with its left towards +y.

Two poses matter:

* the **bind pose**: the pose the body model's mesh and skinning weights come
  in (Anny's is an A-pose with the arms 45 degrees down);
* the **rest pose** of the SMPL-24 skeleton: every local rotation identity,
  arms out to the sides (T-pose), the pose the motion data is defined against.

``canonical_rotations[j]`` (C_j) is the global rotation that takes joint j's
segment (its group of mesh vertices) from the bind pose to the rest pose,
rotating about the joint. Skeleton offsets are the rest-pose joint positions
relative to their parents, so the label skeleton *is* the mesh's skeleton.

A posed vertex is linear blend skinning over the 24 joints::

    v = sum_j w_vj (G_j C_j (x_v - b_j) + p_j)

with x_v the bind vertex, b_j the bind joint, G_j the joint's global rotation
and p_j its world position (forward kinematics of the skeleton).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..skeleton import NUM_JOINTS, PARENTS, Skeleton

# per-vertex surface classes used for clothing and skin
SURFACE_SKIN, SURFACE_EYE, SURFACE_INNER = 0, 1, 2
# limb a vertex lies on (for sleeve and trouser lengths)
LIMB_NONE, LIMB_ARM, LIMB_LEG = 0, 1, 2


@dataclass(frozen=True, eq=False)
class SurfaceCoords:
    """Per-vertex coordinates that clothing and skin regions are defined on.

    Attributes:
        group: [V] the SMPL-24 joint whose segment dominates the vertex.
        limb: [V] LIMB_NONE, LIMB_ARM or LIMB_LEG.
        along: [V] position along the limb in the rest pose: 0 at the shoulder
            (hip), 1 at the wrist (ankle), beyond 1 on the hand (foot); 0 off limbs.
        rest_position: [V, 3] vertex in the rest (T-) pose, pelvis joint at the
            origin (m); the coordinates of procedural (solid) textures.
        surface: [V] SURFACE_SKIN, SURFACE_EYE or SURFACE_INNER (mouth, eye sockets).
        height: [V] rest-pose height above the soles (m).
    """

    group: np.ndarray
    limb: np.ndarray
    along: np.ndarray
    rest_position: np.ndarray
    surface: np.ndarray
    height: np.ndarray


@dataclass(frozen=True, eq=False)
class RiggedBody:
    """A body model at one shape, ready to be posed by SMPL-24 motion.

    Attributes:
        name: body model ("anny", "smpl", ...).
        shape: the shape parameters used (phenotypes or betas), for the record.
        faces: [F, 3] triangle vertex indices (int32, counter-clockwise outside).
        bind_vertices: [V, 3] mesh in the bind pose (m, world axes, pelvis joint at the origin).
        bind_joints: [24, 3] SMPL-24 joint positions in the bind pose (m).
        canonical_rotations: [24, 3, 3] C_j, bind pose -> rest pose, per joint segment.
        skin_joints, skin_weights: [V, K] the K most influential joints of each
            vertex and their weights (summing to 1).
        skeleton: the label skeleton (rest-pose offsets of this body).
        sole_height: height (m) of the ankle joints above the soles at rest.
        eyes_in_head: [3] midpoint of the eyes in the Head joint frame at rest (m).
        joint_depth: [24] how deep (m) each joint lies under the skin, at most;
            the tolerance of the depth test for joint visibility.
        surface: per-vertex coordinates for clothing (see :class:`SurfaceCoords`).
        extras: model-specific data (e.g. Anny bone groups) for checks.
    """

    name: str
    shape: dict[str, float]
    faces: np.ndarray
    bind_vertices: np.ndarray
    bind_joints: np.ndarray
    canonical_rotations: np.ndarray
    skin_joints: np.ndarray
    skin_weights: np.ndarray
    skeleton: Skeleton
    sole_height: float
    eyes_in_head: np.ndarray
    joint_depth: np.ndarray
    surface: SurfaceCoords
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def num_vertices(self) -> int:
        return int(self.bind_vertices.shape[0])

    def standing_pelvis_height(self) -> float:
        """Pelvis height (m) that puts the soles on z = 0 in the rest pose."""
        rest = self.skeleton.rest_positions()
        ankles = rest[[3, 7], 2].mean()
        return float(-ankles + self.sole_height)

    def dense_weights(self) -> np.ndarray:
        """Skinning weights as a dense [V, 24] matrix."""
        w = np.zeros((self.num_vertices, NUM_JOINTS))
        np.add.at(w, (np.arange(self.num_vertices)[:, None], self.skin_joints), self.skin_weights)
        return w


def rest_from_bind(bind_joints: np.ndarray, canonical_rotations: np.ndarray) -> np.ndarray:
    """Rest-pose joint positions [24, 3] (pelvis at its bind position) from bind joints.

    Each segment p -> j is rotated by its parent's C_p: r_j = r_p + C_p (b_j - b_p).
    """
    rest = np.zeros_like(bind_joints)
    rest[0] = bind_joints[0]
    for j in range(1, NUM_JOINTS):
        p = PARENTS[j]
        rest[j] = rest[p] + canonical_rotations[p] @ (bind_joints[j] - bind_joints[p])
    return rest


def offsets_from_rest(rest_joints: np.ndarray) -> np.ndarray:
    """SMPL-24 offsets [24, 3] (each joint relative to its parent) from rest positions."""
    off = np.zeros_like(rest_joints)
    for j in range(1, NUM_JOINTS):
        off[j] = rest_joints[j] - rest_joints[PARENTS[j]]
    return off
