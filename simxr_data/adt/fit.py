"""Fit the SMPL-24 skeleton to ADT joint positions (torch, per sequence).

1. Bone lengths: each SMPL-24 bone is scaled so that its length matches the
   median distance between the corresponding ADT joints (limbs, hip width,
   collar, spine, neck-head; left and right averaged). This is the per-bone
   length term, solved in closed form once per sequence.
2. Initial pose: each limb bone is swung from its rest direction onto the
   observed direction; the pelvis frame comes from the hips and the spine.
3. Per window of frames (warm-started from the previous window): root
   translation and 6D rotations of all 24 joints minimise the weighted joint
   distance (table in :mod:`simxr_data.adt.correspondence`) plus temporal
   smoothness (joint accelerations), a hinge prior for knees and elbows (no
   sideways bend, no hyperextension) and a small prior keeping unobserved
   twists (hands, toes) near rest; Adam, then L-BFGS.

Units: metres, seconds; quaternions (x, y, z, w); 6D = the first two columns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ..rotations import rotmat_to_quat, swing_rotation
from ..skeleton import JOINT_INDEX as J
from ..skeleton import NUM_JOINTS, PARENTS, Skeleton
from .betas import fit_betas, load_shape_space, measured_distances
from .correspondence import CORE, OFFSET, SMPL_JOINT, WEIGHT
from .reader import ADT_JOINT_NAMES

_A = {n: i for i, n in enumerate(ADT_JOINT_NAMES)}
# (SMPL joint whose offset is the bone, ADT start, ADT end) for bone-length estimates
_BONES = [
    (f"{s}_{child}", f"{s}{a}", f"{s}{b}")
    for s in "LR"
    for child, a, b in (
        ("Knee", "Thigh", "Shin"),
        ("Ankle", "Shin", "Foot"),
        ("Toe", "Foot", "Toe"),
        ("Elbow", "UArm", "FArm"),
        ("Wrist", "FArm", "Hand"),
        ("Shoulder", "Shoulder", "UArm"),
    )
]
_HINGES = {"L_Knee": (0, 1, 0), "R_Knee": (0, 1, 0), "L_Elbow": (0, 0, -1), "R_Elbow": (0, 0, 1)}
# Rotations the joints do not pin down, kept near rest: the whole local
# rotation (None) or its twist about one local axis (the bone's).
_TWIST_PRIOR = {
    "L_Hand": None,
    "R_Hand": None,
    "L_Toe": None,
    "R_Toe": None,
    "Torso": None,
    "Spine": None,
    "Chest": None,
    "L_Ankle": None,
    "R_Ankle": None,
    "L_Wrist": (0, 1, 0),
    "R_Wrist": (0, 1, 0),
}


@dataclass(frozen=True)
class FitConfig:
    window: int = 240  # frames per optimisation window
    overlap: int = 20  # frames shared with the previous window (warm start)
    adam_iters: int = 120
    adam_lr: float = 0.02
    lbfgs_iters: int = 25
    smooth_weight: float = 0.02  # per (m/frame^2)^2 of joint acceleration, relative to m^2 of error
    hinge_weight: float = 0.05
    twist_weight: float = 0.002
    smpl_model: str | None = None  # SMPL model file: fit its betas too (adt.betas); None: bone lengths only


@dataclass(frozen=True)
class FitResult:
    skeleton: Skeleton  # mean-shape SMPL-24 with fitted bone lengths
    root_translation: np.ndarray  # [T, 3]
    local_quats: np.ndarray  # [T, 24, 4] (x, y, z, w)
    residual: np.ndarray  # [T, 51] distance (m) of each ADT joint to its model point, NaN if unobserved
    betas: np.ndarray | None = None  # [B] SMPL shape when fitted (FitConfig.smpl_model), else None

    def core_error(self) -> float:
        """Mean distance (m) over the corresponding (weight >= 0.5) joints."""
        return float(np.nanmean(self.residual[:, CORE]))


def _roma():
    """roma, imported on first use: importing it pulls in torch._dynamo (seconds on a
    slow machine), which every command that imports this module but fits nothing
    (the whole CLI) would pay."""
    import roma

    return roma


def fit_bone_lengths(targets: np.ndarray, base: Skeleton) -> Skeleton:
    """Scale ``base``'s bones to the median observed lengths (see module doc)."""
    off = base.offsets.copy()
    rest = base.rest_positions()

    def observed(a: str, b: str) -> float:
        return float(np.nanmedian(np.linalg.norm(targets[:, _A[a]] - targets[:, _A[b]], axis=-1)))

    for side_pair in zip(_BONES[:6], _BONES[6:]):
        ratio = np.mean([observed(a, b) / np.linalg.norm(off[J[j]]) for j, a, b in side_pair])
        for j, _, _ in side_pair:
            off[J[j]] *= ratio
    hip_ratio = observed("LThigh", "RThigh") / np.linalg.norm(rest[J["L_Hip"]] - rest[J["R_Hip"]])
    for j in ("L_Hip", "R_Hip"):
        off[J[j], 1] *= hip_ratio
    hip_mid = 0.5 * (rest[J["L_Hip"]] + rest[J["R_Hip"]])
    spine_ratio = observed("Skeleton", "Neck") / np.linalg.norm(rest[J["Neck"]] - hip_mid)
    for j in ("Torso", "Spine", "Chest", "Neck", "L_Thorax", "R_Thorax"):
        off[J[j]] *= spine_ratio
    off[J["Head"]] *= observed("Neck", "Head") / np.linalg.norm(off[J["Head"]])
    for side in "LR":  # hands follow the forearm
        off[J[f"{side}_Hand"]] *= np.linalg.norm(off[J[f"{side}_Wrist"]]) / np.linalg.norm(
            base.offsets[J[f"{side}_Wrist"]]
        )
    if not np.all(np.isfinite(off)):
        raise ValueError("bone lengths could not be estimated (too few observed frames)")
    return Skeleton(off)


def initial_rotations(targets: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """Global rotations [T, 24, 3, 3]: pelvis from hips and spine, limbs swung onto targets."""
    t = targets
    left = t[:, _A["LThigh"]] - t[:, _A["RThigh"]]
    up = t[:, _A["Neck"]] - t[:, _A["Skeleton"]]
    up = up - np.sum(up * left, -1, keepdims=True) * left / np.sum(left * left, -1, keepdims=True)
    y, z = left / np.linalg.norm(left, axis=-1, keepdims=True), up / np.linalg.norm(up, axis=-1, keepdims=True)
    glob = np.tile(np.eye(3), (len(t), NUM_JOINTS, 1, 1))
    glob[:, 0] = np.stack([np.cross(y, z), y, z], axis=-1)
    aims = {
        f"{s}_{j}": (f"{s}{a}", f"{s}{b}", f"{s}_{c}")
        for s in "LR"
        for j, a, b, c in (
            ("Hip", "Thigh", "Shin", "Knee"),
            ("Knee", "Shin", "Foot", "Ankle"),
            ("Thorax", "Shoulder", "UArm", "Shoulder"),
            ("Shoulder", "UArm", "FArm", "Elbow"),
            ("Elbow", "FArm", "Hand", "Wrist"),
        )
    }
    for j in range(1, NUM_JOINTS):
        glob[:, j] = glob[:, PARENTS[j]]
        name = list(J)[j]
        if name in aims:
            a, b, child = aims[name]
            current = glob[:, j] @ skeleton.offsets[J[child]]
            glob[:, j] = swing_rotation(current, t[:, _A[b]] - t[:, _A[a]]) @ glob[:, j]
    return glob


def _fill_gaps(targets: np.ndarray) -> np.ndarray:
    """Linearly interpolate NaN frames per joint coordinate (for initialisation only)."""
    out = targets.copy()
    frames = np.arange(len(targets))
    for k in range(targets.shape[1]):
        ok = np.isfinite(targets[:, k, 0])
        if ok.any() and not ok.all():
            for d in range(3):
                out[:, k, d] = np.interp(frames, frames[ok], targets[ok, k, d])
    return out


class _Problem:
    """Loss for one window; tensors in float64 on the CPU."""

    def __init__(self, skeleton: Skeleton, targets: np.ndarray, cfg: FitConfig):
        self.sk, self.cfg = skeleton, cfg
        mask = np.isfinite(targets).all(-1)
        self.target = torch.tensor(np.nan_to_num(targets))
        self.w = torch.tensor(WEIGHT[None, :] * mask)
        self.smpl_joint = torch.tensor(SMPL_JOINT)
        self.offset = torch.tensor(OFFSET * self._offset_scale(skeleton))
        self.hinges = [(J[n], torch.tensor(a, dtype=torch.float64)) for n, a in _HINGES.items()]
        # per prior joint: a [3] weight mask in the rotation-vector's axes
        self.twist_joints = torch.tensor([J[n] for n in _TWIST_PRIOR])
        self.twist_axes = torch.tensor(
            [(1.0, 1.0, 1.0) if a is None else a for a in _TWIST_PRIOR.values()], dtype=torch.float64
        )

    @staticmethod
    def _offset_scale(skeleton: Skeleton) -> np.ndarray:
        """Correspondence offsets grow with the bone they hang on (parent bone's scale)."""
        base = Skeleton().bone_lengths
        scale = np.where(base > 0, skeleton.bone_lengths / np.where(base > 0, base, 1.0), 1.0)
        return scale[SMPL_JOINT][:, None]

    def model_points(self, root, rot6d):
        rotmat = _roma().special_gramschmidt(rot6d.reshape(*rot6d.shape[:-1], 3, 2))
        pos, glob = self.sk.forward_kinematics_torch(root, rotmat)
        pts = pos[:, self.smpl_joint] + (glob[:, self.smpl_joint] @ self.offset.unsqueeze(-1)).squeeze(-1)
        return pts, pos, rotmat

    def loss(self, root, rot6d):
        pts, pos, rotmat = self.model_points(root, rot6d)
        data = (self.w * ((pts - self.target) ** 2).sum(-1)).sum() / self.w.sum().clamp(min=1.0)
        acc = pos[2:] - 2 * pos[1:-1] + pos[:-2]
        smooth = (acc**2).sum(-1).mean() if len(pos) > 2 else pos.sum() * 0
        rv = _roma().rotmat_to_rotvec(rotmat)  # the parameters are local rotations
        hinge = 0.0
        for j, axis in self.hinges:
            along = rv[:, j] @ axis
            hinge = hinge + ((rv[:, j] - along[:, None] * axis) ** 2).sum(-1).mean() + torch.relu(-along).pow(2).mean()
        twist = ((rv[:, self.twist_joints] * self.twist_axes) ** 2).sum(-1).mean()
        c = self.cfg
        return data + c.smooth_weight * smooth + c.hinge_weight * hinge + c.twist_weight * twist


def fit_sequence(targets: np.ndarray, cfg: FitConfig | None = None, base: Skeleton | None = None) -> FitResult:
    """Fit SMPL-24 to ADT joints ``targets`` [T, 51, 3] (world, m, 30 fps; NaN = lost).

    The skeleton is ``base`` (default: the mean shape) with bone lengths measured
    from the targets or, with ``cfg.smpl_model``, SMPL's at the fitted betas."""
    cfg = cfg or FitConfig()
    betas = None
    if cfg.smpl_model:
        space = load_shape_space(cfg.smpl_model)
        betas = fit_betas(measured_distances(targets), space)
        skeleton = space.skeleton(betas)
    else:
        skeleton = fit_bone_lengths(targets, base or Skeleton())
    filled = _fill_gaps(targets)
    glob0 = initial_rotations(filled, skeleton)
    local0 = skeleton.global_to_local(glob0)
    root0 = filled[:, _A["Skeleton"]] - np.einsum("tij,j->ti", glob0[:, 0], OFFSET[_A["Skeleton"]])
    n = len(targets)
    root_out, local_out = root0.copy(), local0.copy()
    start = 0
    while start < n:
        stop = min(n, start + cfg.window)
        lo = max(0, start - cfg.overlap) if start else 0
        root_out[lo:stop], local_out[lo:stop] = _fit_window(
            skeleton, targets[lo:stop], root_out[lo:stop], local_out[lo:stop], cfg
        )
        start = stop
    pos, glob = skeleton.forward_kinematics_rotmat(root_out, local_out)
    model = pos[:, SMPL_JOINT] + np.einsum(
        "tkij,kj->tki", glob[:, SMPL_JOINT], OFFSET * _Problem._offset_scale(skeleton)
    )
    residual = np.linalg.norm(model - targets, axis=-1)
    return FitResult(skeleton, root_out, rotmat_to_quat(local_out), residual, betas)


def _fit_window(skeleton, targets, root0, local0, cfg):
    problem = _Problem(skeleton, targets, cfg)
    root = torch.tensor(root0, requires_grad=True)
    rot6d = torch.tensor(local0[..., :, :2].reshape(*local0.shape[:2], 6), requires_grad=True)
    adam = torch.optim.Adam([root, rot6d], lr=cfg.adam_lr)
    for _ in range(cfg.adam_iters):
        adam.zero_grad()
        loss = problem.loss(root, rot6d)
        loss.backward()
        adam.step()
    lbfgs = torch.optim.LBFGS([root, rot6d], max_iter=cfg.lbfgs_iters, line_search_fn="strong_wolfe")

    def closure():
        lbfgs.zero_grad()
        value = problem.loss(root, rot6d)
        value.backward()
        return value

    lbfgs.step(closure)
    with torch.no_grad():
        rotmat = _roma().special_gramschmidt(rot6d.reshape(*rot6d.shape[:-1], 3, 2))
    return root.detach().numpy(), rotmat.numpy()
