"""Batched rotation helpers on top of scipy (rotation matrices, numpy)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def swing_rotation(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Smallest rotations taking unit vectors ``u`` to ``v`` ([..., 3] -> [..., 3, 3])."""
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    axis = np.cross(u, v)
    sin = np.linalg.norm(axis, axis=-1, keepdims=True)
    cos = np.sum(u * v, axis=-1, keepdims=True)
    angle = np.arctan2(sin, cos)
    # Antiparallel vectors: any axis orthogonal to u will do.
    fallback = np.cross(u, np.where(np.abs(u[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]))
    axis = np.where(sin > 1e-12, axis, fallback)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    shape = u.shape[:-1]
    return Rotation.from_rotvec((axis * angle).reshape(-1, 3)).as_matrix().reshape(*shape, 3, 3)


def frame_from_two_vectors(primary: np.ndarray, secondary: np.ndarray) -> np.ndarray:
    """Orthonormal frames [..., 3, 3] whose first column is ``primary`` (normalised)
    and whose second column lies in the plane of ``primary`` and ``secondary``."""
    a = primary / np.linalg.norm(primary, axis=-1, keepdims=True)
    b = secondary - np.sum(secondary * a, axis=-1, keepdims=True) * a
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.stack([a, b, np.cross(a, b)], axis=-1)


def align_two_vectors(
    src_primary: np.ndarray, src_secondary: np.ndarray, dst_primary: np.ndarray, dst_secondary: np.ndarray
) -> np.ndarray:
    """Rotations R with R src_primary ∥ dst_primary exactly and R src_secondary
    in the half-plane of (dst_primary, dst_secondary). Shapes broadcast, [..., 3]."""
    src = frame_from_two_vectors(src_primary, src_secondary)
    dst = frame_from_two_vectors(dst_primary, dst_secondary)
    return dst @ np.swapaxes(src, -1, -2)


def rotmat_to_quat(rotmats: np.ndarray) -> np.ndarray:
    """[..., 3, 3] -> [..., 4] (x, y, z, w) with w >= 0."""
    shape = rotmats.shape[:-2]
    q = Rotation.from_matrix(rotmats.reshape(-1, 3, 3)).as_quat()
    q *= np.where(q[:, 3:] < 0, -1.0, 1.0)
    return q.reshape(*shape, 4)


def make_quats_continuous(quats: np.ndarray) -> np.ndarray:
    """Flip quaternion signs along axis 0 so neighbouring frames agree ([T, ..., 4])."""
    q = quats.copy()
    for t in range(1, q.shape[0]):
        flip = np.sum(q[t] * q[t - 1], axis=-1, keepdims=True) < 0
        q[t] = np.where(flip, -q[t], q[t])
    return q


def geodesic_angle(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Angle (rad) of r1^T r2 for rotation matrices [..., 3, 3]."""
    rel = np.swapaxes(r1, -1, -2) @ r2
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))
