"""Split the Pelvis wrench a plan needs between ground contacts, residual and motion.

The free joint has no actuator: its rows of the equations of motion,

    M_r a + c_r = A f + r,

say the plan's root wrench W0 = M_r a_des + c_r (inverse dynamics without
contacts) must come from ground contact forces ``f`` (``A`` maps them to the
free joint) and the residual force ``r``. What neither supplies must change
the motion: the plan's acceleration moves by the smallest change (in the
metric ``diag(weights)``) that needs e - r less root wrench,

    da = -W^-1 M_r^T G^-1 (e - r),   G = M_r W^-1 M_r^T,   e = W0 - A f,

so the plan stays dynamically consistent and never asks the simulator for a
force nobody applies. The contact forces minimise that change,
``min_{f >= 0} (W0 - A f)^T G^-1 (W0 - A f) + reg^2 |f|^2`` (non-negative least
squares); the residual is e clipped to its bounds.

With pyramidal friction cones every contact constraint row of MuJoCo is one
cone edge whose force is non-negative, and row ``i`` of the constraint
Jacobian ``efc_J`` maps that edge force to generalized forces, so ``A`` is the
first six columns of the ground contact rows, transposed.

Note: the parameters were chosen on the CMU clips (docs/simulation.md); the
metric G^-1 (rather than treating force and torque rows alike) gave the
higher success rate there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls


@dataclass(frozen=True)
class WrenchSplit:
    """How the plan's root wrench is supplied (generalized forces of the free joint)."""

    edge_forces: np.ndarray  # [r] N, >= 0, per ground contact row
    contact: np.ndarray  # [nv] J^T f over all dofs
    residual: np.ndarray  # [6] applied residual (bounded)
    wanted: np.ndarray  # [6] residual that would have removed the need to change the motion
    dacc: np.ndarray  # [nv] change of the planned acceleration


def clip_residual(residual: np.ndarray, max_force: float, max_torque: float) -> np.ndarray:
    """Scale the force [0:3] and torque [3:6] parts of a residual to their bounds."""
    out = residual.copy()
    for part, bound in ((slice(0, 3), max_force), (slice(3, 6), max_torque)):
        norm = float(np.linalg.norm(out[part]))
        if norm > bound:
            out[part] *= bound / norm
    return out


def split_root_wrench(
    edges: np.ndarray, wrench: np.ndarray, mass_matrix: np.ndarray, weights: np.ndarray,
    max_force: float, max_torque: float, reg: float = 0.03,
) -> WrenchSplit:  # fmt: skip
    """The split of the module doc.

    ``edges`` [r, nv] are the Jacobian rows of the ground contacts' cone edges
    (:class:`~simxr_bench.teachers.contact_plan.GroundContacts`); ``wrench`` [6]
    is W0; ``mass_matrix`` [nv, nv] the plan's joint-space inertia; ``weights``
    [nv] the metric of the motion change; ``max_force`` (N) and ``max_torque``
    (N m) bound the residual.
    """
    nv = mass_matrix.shape[0]
    Mr = mass_matrix[:6]
    winv = 1.0 / weights
    G = (Mr * winv) @ Mr.T
    Ginv = np.linalg.inv(G)
    r = edges.shape[0]
    if r:
        A = edges[:, :6].T
        L = np.linalg.cholesky(Ginv)  # Ginv = L L^T: |L^T x|^2 = x^T Ginv x
        lhs = np.vstack([L.T @ A, reg * np.eye(r)])
        rhs = np.concatenate([L.T @ wrench, np.zeros(r)])
        f, _ = nnls(lhs, rhs, maxiter=20 * r)
        contact = edges.T @ f
    else:
        f, contact = np.zeros(0), np.zeros(nv)
    wanted = wrench - contact[:6]
    residual = clip_residual(wanted, max_force, max_torque)
    dacc = -winv * (Mr.T @ (Ginv @ (wanted - residual)))
    return WrenchSplit(f, contact, residual, wanted, dacc)
