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

import math

import mujoco
import numpy as np

from ..sim.hinges import NUM_HINGE_JOINTS, flip_rates, nearest_equivalent
from ..sim.humanoid import HINGE_DOF, HINGE_QPOS, NV


def root_rotation_error(q_sim: np.ndarray, q_plan: np.ndarray, w_plan: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rotation vector [3] from the simulated to the planned Pelvis orientation, and the
    planned angular velocity [3]), both in the simulated Pelvis frame; quaternions
    (w, x, y, z), normalised here; the rotation vector goes the shortest way round."""
    q0 = q_sim / math.sqrt(float(q_sim @ q_sim))
    q1 = q_plan / math.sqrt(float(q_plan @ q_plan))
    inv, rel, rotvec, w1 = np.empty(4), np.empty(4), np.empty(3), np.empty(3)
    mujoco.mju_negQuat(inv, q0)
    mujoco.mju_mulQuat(rel, inv, q1)
    mujoco.mju_quat2Vel(rotvec, rel, 1.0)
    mujoco.mju_rotVecQuat(w1, w_plan, rel)
    return rotvec, w1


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
    rotvec, w1 = root_rotation_error(qpos[3:7], plan_qpos[3:7], plan_qvel[3:6])
    a[3:6] = blend(2.0 * (rotvec - qvel[3:6] * h) / (h * h), (w1 - qvel[3:6]) / h, root_weight)
    return a
