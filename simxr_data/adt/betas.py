"""Optional: SMPL shape (betas) for an ADT fit, with the user's own SMPL model file.

SMPL's rest joints are linear in the shape coefficients,
``J(beta) = J_regressor (v_template + shapedirs beta)``. ADT measures the
distances between corresponding joints that a rigid bone (or the pelvis,
or the shoulder girdle) keeps fixed: thigh, shin, upper arm, forearm, hip
width, shoulder width, trunk, neck. The betas minimise, 3D-SMPLify style,

    sum_pairs (|J_a(beta) - J_b(beta)| - d_ab)^2 + prior |beta|^2

(``d_ab`` the median ADT distance, SMPL's Gaussian shape prior beta ~ N(0, I));
Gauss-Newton from beta = 0 converges in a few steps (the distances are nearly
linear in beta). The pose is then fitted again with the skeleton of SMPL at
those betas, its bone lengths held (:func:`~simxr_data.adt.fit.fit_sequence`).
Axes: ours (Z up, x forward, y left); SMPL's (Y up, facing +z, left at +x) are
turned by ``R_OURS_SMPL``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..body.model_pickle import read_model_file
from ..body.smpl_body import R_OURS_SMPL, SMPL_ORDER, model_file
from ..errors import InputError
from ..skeleton import JOINT_INDEX, PARENTS, Skeleton
from .reader import ADT_JOINT_NAMES

#: (SMPL-24 joint, SMPL-24 joint, ADT joint, ADT joint): distances both skeletons measure
MEASURED_PAIRS: tuple[tuple[str, str, str, str], ...] = tuple(
    (f"{s}_{a}", f"{s}_{b}", f"{s}{c}", f"{s}{d}")
    for s in "LR"
    for a, b, c, d in (
        ("Hip", "Knee", "Thigh", "Shin"),
        ("Knee", "Ankle", "Shin", "Foot"),
        ("Shoulder", "Elbow", "UArm", "FArm"),
        ("Elbow", "Wrist", "FArm", "Hand"),
        ("Hip", "Shoulder", "Thigh", "UArm"),
    )
) + (
    ("L_Hip", "R_Hip", "LThigh", "RThigh"),
    ("L_Shoulder", "R_Shoulder", "LUArm", "RUArm"),
    ("Neck", "Head", "Neck", "Head"),
)
SHAPE_PRIOR = 1e-5  # m^2 per unit beta^2: a 3 mm distance error weighs like one standard deviation
GAUSS_NEWTON_STEPS = 8


@dataclass(frozen=True)
class ShapeSpace:
    """Rest joints of an SMPL model as a linear function of its betas (our axes, m):
    ``joints(beta) = base [24, 3] + basis [24, 3, B] @ beta``."""

    base: np.ndarray
    basis: np.ndarray
    source: str

    @property
    def num_betas(self) -> int:
        return self.basis.shape[-1]

    def joints(self, betas: np.ndarray) -> np.ndarray:
        return self.base + self.basis @ np.asarray(betas, dtype=np.float64)

    def skeleton(self, betas: np.ndarray) -> Skeleton:
        """The SMPL-24 skeleton of the model at ``betas`` (rest offsets = joint - parent)."""
        j = self.joints(betas)
        offsets = np.zeros_like(j)
        offsets[1:] = j[1:] - j[np.asarray(PARENTS[1:])]
        return Skeleton(offsets)


@functools.lru_cache(maxsize=4)
def load_shape_space(model_path: str, num_betas: int = 10) -> ShapeSpace:
    """The :class:`ShapeSpace` of an SMPL model file (or folder), read without running code
    from it (:mod:`simxr_data.body.model_pickle`) and built with ``smplx``."""
    path = Path(model_path)
    if not path.exists():
        raise InputError(path, "SMPL model file or folder not found")
    try:
        import smplx
    except ImportError:
        raise InputError(path, "fitting betas needs the 'smplx' package: pip install 'simxr[smpl]'") from None
    file = model_file("smpl", path)
    data = read_model_file(file)  # never smplx's own unrestricted pickle.load
    try:
        model = smplx.SMPL(str(file), data_struct=smplx.utils.Struct(**data), num_betas=num_betas)
    except Exception as exc:  # noqa: BLE001 - smplx raises assorted errors for missing or bad files
        raise InputError(path, f"cannot load the SMPL model: {exc}") from None
    regressor = model.J_regressor.double().numpy()  # [24, V]
    v0 = model.v_template.double().numpy()  # [V, 3]
    dirs = model.shapedirs.double().numpy()  # [V, 3, B]
    order = [JOINT_INDEX[n] for n in SMPL_ORDER]
    base, basis = np.zeros((24, 3)), np.zeros((24, 3, dirs.shape[-1]))
    base[order] = (regressor @ v0) @ R_OURS_SMPL.T
    basis[order] = np.einsum("ij,jvb,kv->ikb", regressor, dirs, R_OURS_SMPL)
    return ShapeSpace(base, basis, str(path))


def measured_distances(targets: np.ndarray) -> np.ndarray:
    """Median distance [P] over frames of each :data:`MEASURED_PAIRS` ADT pair (targets
    [T, 51, 3], NaN where lost)."""
    index = {n: i for i, n in enumerate(ADT_JOINT_NAMES)}
    a = np.array([index[p[2]] for p in MEASURED_PAIRS])
    b = np.array([index[p[3]] for p in MEASURED_PAIRS])
    return np.nanmedian(np.linalg.norm(targets[:, a] - targets[:, b], axis=-1), axis=0)


def fit_betas(distances: np.ndarray, space: ShapeSpace, prior: float = SHAPE_PRIOR) -> np.ndarray:
    """Betas [B] whose rest joints best reproduce ``distances`` [P] (see module doc)."""
    a = np.array([JOINT_INDEX[p[0]] for p in MEASURED_PAIRS])
    b = np.array([JOINT_INDEX[p[1]] for p in MEASURED_PAIRS])
    ok = np.isfinite(distances)
    if not ok.any():
        raise ValueError("no measured distances (every pair lost)")
    a, b, d = a[ok], b[ok], distances[ok]
    diff_basis = space.basis[a] - space.basis[b]  # [P, 3, B]
    betas = np.zeros(space.num_betas)
    for _ in range(GAUSS_NEWTON_STEPS):
        v = space.joints(betas)[a] - space.joints(betas)[b]
        length = np.linalg.norm(v, axis=-1)
        J = np.einsum("pk,pkb->pb", v / length[:, None], diff_basis)
        r = length - d
        step = np.linalg.solve(J.T @ J + prior * np.eye(space.num_betas), -(J.T @ r + prior * betas))
        betas = betas + step
        if np.abs(step).max() < 1e-6:
            break
    return betas
