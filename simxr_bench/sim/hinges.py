"""Local joint rotations <-> the humanoid's three hinge angles per joint.

A joint with hinge order "abc" (a permutation of "xyz") has local rotation
R = R_a(q0) R_b(q1) R_c(q2): intrinsic Tait-Bryan angles, scipy's
``Rotation.from_euler("ABC", ...)`` with capital letters. Every rotation has
two angle triples (the "branches"), (q0, q1, q2) and (q0 + pi, pi - q1, q2 + pi),
each defined up to multiples of 2 pi; a trajectory is made continuous by
choosing, frame by frame, the branch and the multiples nearest the previous
frame. Angles in radians; arrays put joints (23, Pelvis excluded) before the
three hinges: [..., 23, 3], flattened to [..., 69] in joint-then-hinge order,
the order of the MJCF's joints and actuators.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from simxr_data.skeleton import JOINT_NAMES, NUM_JOINTS

from .spec import HumanoidSpec

NUM_HINGE_JOINTS = NUM_JOINTS - 1  # every joint but the Pelvis
NUM_HINGES = 3 * NUM_HINGE_JOINTS  # 69


def _groups(spec: HumanoidSpec) -> dict[str, list[int]]:
    """Hinge joints (0-based among the 23) grouped by hinge order."""
    out: dict[str, list[int]] = {}
    for k, name in enumerate(JOINT_NAMES[1:]):
        out.setdefault(spec.order(name), []).append(k)
    return out


def rotmats_to_hinges(local_rotmats: np.ndarray, spec: HumanoidSpec) -> np.ndarray:
    """Principal-branch hinge angles [..., 23, 3] (middle angle in [-pi/2, pi/2])
    of the local rotations of joints 1..23, ``local_rotmats`` [..., 24 or 23, 3, 3]."""
    rot = local_rotmats[..., -NUM_HINGE_JOINTS:, :, :]
    batch = rot.shape[:-3]
    out = np.empty((*batch, NUM_HINGE_JOINTS, 3))
    for order, idx in _groups(spec).items():
        sub = rot[..., idx, :, :].reshape(-1, 3, 3)
        out[..., idx, :] = Rotation.from_matrix(sub).as_euler(order.upper()).reshape(*batch, len(idx), 3)
    return out


def hinges_to_rotmats(hinges: np.ndarray, spec: HumanoidSpec) -> np.ndarray:
    """Local rotation matrices [..., 23, 3, 3] of hinge angles [..., 23, 3] (or [..., 69])."""
    h = hinges.reshape(*hinges.shape[:-1], NUM_HINGE_JOINTS, 3) if hinges.shape[-1] == NUM_HINGES else hinges
    batch = h.shape[:-2]
    out = np.empty((*batch, NUM_HINGE_JOINTS, 3, 3))
    for order, idx in _groups(spec).items():
        sub = h[..., idx, :].reshape(-1, 3)
        out[..., idx, :, :] = Rotation.from_euler(order.upper(), sub).as_matrix().reshape(*batch, len(idx), 3, 3)
    return out


_BRANCH_SIGN = np.array([1.0, -1.0, 1.0])  # d(other branch) / d(hinges), per hinge of a joint


def other_branch(hinges: np.ndarray) -> np.ndarray:
    """The second angle triple of the same rotations, [..., 3] -> [..., 3]:
    (q0 + pi, pi - q1, q2 + pi)."""
    return hinges * _BRANCH_SIGN + np.pi


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


def nearest_equivalent(hinges: np.ndarray, near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The representation of ``hinges`` [..., 23, 3] closest to ``near`` (same shape):
    branch and multiples of 2 pi chosen per joint. Returns the angles and a bool
    [..., 23] that is True where the other branch was taken (its middle-angle rate
    then changes sign: d(pi - q1) = -dq1)."""
    a = near + wrap(hinges - near)
    alt = other_branch(hinges)
    b = near + wrap(alt - near)
    da, db = a - near, b - near
    flip = (db * db).sum(axis=-1) < (da * da).sum(axis=-1)
    return np.where(flip[..., None], b, a), flip


def continuous_hinges(local_rotmats: np.ndarray, spec: HumanoidSpec) -> np.ndarray:
    """Hinge angles [T, 23, 3] of a rotation trajectory [T, 24 or 23, 3, 3], continuous in time."""
    principal = rotmats_to_hinges(local_rotmats, spec)
    out = np.empty_like(principal)
    out[0] = principal[0]
    for t in range(1, principal.shape[0]):
        out[t], _ = nearest_equivalent(principal[t], out[t - 1])
    return out


def flip_rates(rates: np.ndarray, flip: np.ndarray) -> np.ndarray:
    """Hinge rates [..., 23, 3] of the other branch where ``flip`` [..., 23] is set."""
    sign = np.where(flip[..., None], _BRANCH_SIGN, 1.0)
    return rates * sign
