"""Pose a body with SMPL-24 motion: retarget the clip, run forward kinematics, skin.

The motion's local rotations are kept as they are; only the root translation
is rescaled by the ratio of standing pelvis heights (body / clip skeleton), so
that a clip standing on the floor stands on it with the new body too and the
stride scales with the legs. The result is a :class:`MotionClip` on the body's
own skeleton, which is what the labels record.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..motion import MotionClip
from .model import RiggedBody
from .skinning import Skinner


@dataclass(frozen=True, eq=False)
class PosedBody:
    """One sequence of a posed body (world frame, m).

    Attributes:
        clip: the motion on the body's skeleton (root translation rescaled).
        joints: [T, 24, 3] global joint positions (float64).
        rotations: [T, 24, 3, 3] global joint rotations.
        vertices: [T, V, 3] posed mesh (float32).
        normals: [T, V, 3] unit vertex normals (float32).
    """

    clip: MotionClip
    joints: np.ndarray
    rotations: np.ndarray
    vertices: np.ndarray
    normals: np.ndarray

    @property
    def num_frames(self) -> int:
        return int(self.joints.shape[0])


def retarget_clip(clip: MotionClip, body: RiggedBody) -> MotionClip:
    """``clip`` on ``body``'s skeleton: same local rotations, root translation scaled."""
    scale = body.standing_pelvis_height() / clip.skeleton.standing_pelvis_height()
    meta = dict(clip.metadata)
    meta["root_scale"] = float(scale)
    return replace(clip, root_translation=clip.root_translation * scale, skeleton=body.skeleton, metadata=meta)


def pose_body(body: RiggedBody, clip: MotionClip, skinner: Skinner | None = None) -> PosedBody:
    """Retarget ``clip`` to ``body`` and pose the mesh for every frame (batched)."""
    skinner = skinner or Skinner(body)
    on_body = retarget_clip(clip, body)
    joints, rotations = on_body.global_transforms()
    vertices = skinner.skin(rotations, joints)
    return PosedBody(on_body, joints, rotations, vertices, skinner.normals(vertices))
