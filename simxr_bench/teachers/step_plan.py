"""One control step's plan: the constant acceleration that heads for the next reference frame.

For every dof, from the simulated (q0, v0) to the reference plan's (q1, v1)
over one step h, the acceleration minimising

    |q_end - q1|^2 + (w h)^2 |v_end - v1|^2,   q_end = q0 + v0 h + a h^2 / 2,  v_end = v0 + a h,

is a = (a_pos / 4 + w^2 a_vel) / (1/4 + w^2), with a_pos = 2 (q1 - q0 - v0 h) / h^2
(lands the position) and a_vel = (v1 - v0) / h (lands the velocity). w = 1/2
removes a double integrator's error in two steps (deadbeat); larger w is
softer. Hinge angles are compared in the representation nearest the
simulated ones (:func:`~simxr_bench.sim.hinges.nearest_equivalent`); the root
orientation error is a rotation vector in the simulated Pelvis frame, where
the free joint's angular velocity lives. Quaternions here are MuJoCo's
(w, x, y, z).
"""

from __future__ import annotations

import numpy as np

from ..sim.hinges import NUM_HINGE_JOINTS, flip_rates, nearest_equivalent
from ..sim.humanoid import HINGE_DOF, HINGE_QPOS, NV


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (np.cross costs ten times more at this size)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (w, x, y, z) quaternions."""
    aw, av, bw, bv = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[aw * bw - av @ bv], aw * bv + bw * av + _cross(av, bv)])


def quat_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) of a unit (w, x, y, z) quaternion, shortest way round."""
    if q[0] < 0:
        q = -q
    s = float(np.linalg.norm(q[1:]))
    if s < 1e-12:
        return 2.0 * q[1:]
    return (2.0 * np.arctan2(s, q[0]) / s) * q[1:]


def quat_apply(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vector v by the unit (w, x, y, z) quaternion q."""
    w, u = q[0], q[1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def blend(a_pos: np.ndarray, a_vel: np.ndarray, velocity_weight: float) -> np.ndarray:
    """The constant acceleration of the module doc."""
    w2 = 4.0 * velocity_weight**2
    return (a_pos + w2 * a_vel) / (1.0 + w2)


def step_acceleration(qpos: np.ndarray, qvel: np.ndarray, plan_qpos: np.ndarray, plan_qvel: np.ndarray, h: float,
                      hinge_weight: float, root_weight: float, root_xy_weight: float | None = None) -> np.ndarray:  # fmt: skip
    """The planned acceleration [75] (module doc); ``*_weight`` are w for the hinges, the
    root and (if given) the root's horizontal position apart."""
    a = np.empty(NV)
    shape = (NUM_HINGE_JOINTS, 3)
    q1, flip = nearest_equivalent(plan_qpos[HINGE_QPOS].reshape(shape), qpos[HINGE_QPOS].reshape(shape))
    v1 = flip_rates(plan_qvel[HINGE_DOF].reshape(shape), flip).reshape(-1)
    vh = qvel[HINGE_DOF]
    a[HINGE_DOF] = blend(2.0 * (q1.reshape(-1) - qpos[HINGE_QPOS] - vh * h) / (h * h), (v1 - vh) / h, hinge_weight)
    a[:3] = blend(2.0 * (plan_qpos[:3] - qpos[:3] - qvel[:3] * h) / (h * h), (plan_qvel[:3] - qvel[:3]) / h,
                  root_weight)  # fmt: skip
    if root_xy_weight is not None:
        a[:2] = blend(2.0 * (plan_qpos[:2] - qpos[:2] - qvel[:2] * h) / (h * h), (plan_qvel[:2] - qvel[:2]) / h,
                      root_xy_weight)  # fmt: skip
    q0 = qpos[3:7] / np.linalg.norm(qpos[3:7])
    rel = quat_mul(q0 * np.array([1.0, -1.0, -1.0, -1.0]), plan_qpos[3:7] / np.linalg.norm(plan_qpos[3:7]))
    w1 = quat_apply(rel, plan_qvel[3:6])  # reference angular velocity in the simulated Pelvis axes
    a[3:6] = blend(2.0 * (quat_rotvec(rel) - qvel[3:6] * h) / (h * h), (w1 - qvel[3:6]) / h, root_weight)
    return a
