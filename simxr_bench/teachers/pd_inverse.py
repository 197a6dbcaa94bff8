"""PD targets that land each hinge where a plan says, through MuJoCo's integrator.

Each hinge is modelled on its own over one control step as

    I qdd = kp (q* - q) - kv qd - b,

with ``I`` its diagonal entry of the mass matrix (armature included), ``b``
the rest of the torque it must overcome (gravity, Coriolis, coupling to the
other joints, contacts; constant over the step), ``kp``/``kv`` its actuator
gains and ``q*`` the constant PD target. MuJoCo's ``implicitfast`` integrator
with actuator damping advances one substep of length ``dt`` as

    v' = v + dt (kp (q* - q) - kv v - b) / (I + dt kv),   q' = q + dt v',

a linear map x' = A x + B u of x = (q, v) with input u = kp q* - b. After
``n`` substeps x_n = A^n x_0 + (sum_i A^i) B u, so the target that makes the
hinge end the step at ``q_end`` follows in closed form (:func:`pd_targets`).
"""

from __future__ import annotations

import numpy as np


def step_maps(inertia: np.ndarray, kp: np.ndarray, kv: np.ndarray, dt: float, substeps: int
              ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(A^n [J, 2, 2], (sum_{i<n} A^i) B [J, 2]) of the per-hinge substep map (module doc)."""
    c = dt / (inertia + dt * kv)
    A = np.empty((inertia.shape[0], 2, 2))
    A[:, 1, 0] = -c * kp
    A[:, 1, 1] = 1.0 - c * kv
    A[:, 0, 0] = 1.0 + dt * A[:, 1, 0]
    A[:, 0, 1] = dt * A[:, 1, 1]
    B = np.stack([dt * c, c], axis=-1)
    An = np.linalg.matrix_power(A, substeps)
    eye = np.eye(2)
    # sum_{i<n} A^i = (I - A)^-1 (I - A^n); I - A is invertible for kp > 0
    SB = np.linalg.solve(eye - A, ((eye - An) @ B[..., None]))[..., 0]
    return An, SB


def pd_targets(q0: np.ndarray, v0: np.ndarray, q_end: np.ndarray, v_end: np.ndarray, bias: np.ndarray,
               inertia: np.ndarray, kp: np.ndarray, kv: np.ndarray, dt: float, substeps: int,
               velocity_weight: float = 0.0) -> np.ndarray:  # fmt: skip
    """PD targets q* [J] with which each hinge, started at (q0, v0), ends ``substeps``
    substeps of ``dt`` closest to (q_end, v_end): least squares of
    (q_n - q_end)^2 + velocity_weight^2 (v_n - v_end)^2 (weight in seconds) under
    the model of the module doc; weight 0 lands the position exactly."""
    An, SB = step_maps(inertia, kp, kv, dt, substeps)
    eq = q_end - (An[:, 0, 0] * q0 + An[:, 0, 1] * v0)
    ev = v_end - (An[:, 1, 0] * q0 + An[:, 1, 1] * v0)
    w2 = velocity_weight**2
    u = (SB[:, 0] * eq + w2 * SB[:, 1] * ev) / (SB[:, 0] ** 2 + w2 * SB[:, 1] ** 2)
    return (u + bias) / kp
