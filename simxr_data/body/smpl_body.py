"""Optional SMPL / SMPL-X bodies, through the ``smplx`` package and the user's own model files.

Never shipped, never required: only ``--body smpl|smplx --body-model PATH``
gets here. SMPL's 24 joints are SMPL-24 (in SMPL's order, mapped to ours
below); SMPL-X's first 22 are the same body joints, its middle-finger base
joints stand in for the hands, and every finger, jaw and eye joint is merged
into its hand or head segment. SMPL's bind pose is already the T-pose, so
C_j = I. Axes: SMPL is Y up facing +z with its left at +x, ours is Z up
facing +x with the left at +y.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..skeleton import JOINT_INDEX, NUM_JOINTS, Skeleton
from .model import RiggedBody, offsets_from_rest
from .surface import joint_depths, surface_coords

R_OURS_SMPL = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: SMPL joint order -> our joint names
SMPL_ORDER = ("Pelvis", "L_Hip", "R_Hip", "Torso", "L_Knee", "R_Knee", "Spine", "L_Ankle", "R_Ankle",
              "Chest", "L_Toe", "R_Toe", "Neck", "L_Thorax", "R_Thorax", "Head", "L_Shoulder",
              "R_Shoulder", "L_Elbow", "R_Elbow", "L_Wrist", "R_Wrist", "L_Hand", "R_Hand")  # fmt: skip
SMPLX_HANDS = {"L_Hand": 28, "R_Hand": 43}  # left_middle1, right_middle1


def _groups_smplx(parents: np.ndarray) -> np.ndarray:
    """Segment (our joint index) of each SMPL-X joint."""
    ours = {i: JOINT_INDEX[n] for i, n in enumerate(SMPL_ORDER[:22])}
    out = np.zeros(len(parents), dtype=int)
    for i in range(len(parents)):
        a = i
        while a not in ours and a not in SMPLX_HANDS.values():
            a = int(parents[a])
        out[i] = ours.get(a, JOINT_INDEX["L_Hand"] if a == 28 else JOINT_INDEX["R_Hand"])
    for i in range(25, 55):  # fingers: the hand segment of their side
        out[i] = JOINT_INDEX["L_Hand"] if i < 40 else JOINT_INDEX["R_Hand"]
    return out


@functools.lru_cache(maxsize=8)
def _build(kind: str, path: str, betas: tuple[float, ...]) -> RiggedBody:
    try:
        import smplx
        import torch
    except ImportError:
        raise InputError(path, "--body smpl/smplx needs the 'smplx' package (pip install smplx)") from None
    try:
        model = smplx.create(path, model_type=kind, num_betas=max(10, len(betas)), gender="neutral")
    except Exception as exc:  # smplx raises assorted errors for missing or bad files
        raise InputError(path, f"cannot load the {kind} model: {exc}") from None
    b = torch.zeros(1, model.num_betas)
    b[0, : len(betas)] = torch.tensor(betas)
    with torch.no_grad():
        out = model(betas=b, return_verts=True)
    verts = out.vertices[0].numpy() @ R_OURS_SMPL.T
    joints_all = out.joints[0].numpy() @ R_OURS_SMPL.T
    weights = model.lbs_weights.numpy()
    parents = model.parents.numpy()
    if kind == "smpl":
        groups = np.array([JOINT_INDEX[n] for n in SMPL_ORDER])
        bind = np.zeros((NUM_JOINTS, 3))
        bind[groups] = joints_all[:24]
    else:
        groups = _groups_smplx(parents)
        bind = np.zeros((NUM_JOINTS, 3))
        for i, n in enumerate(SMPL_ORDER[:22]):
            bind[JOINT_INDEX[n]] = joints_all[i]
        for n, i in SMPLX_HANDS.items():
            bind[JOINT_INDEX[n]] = joints_all[i]
    dense = np.zeros((len(verts), NUM_JOINTS))
    np.add.at(dense, (slice(None), groups), weights[:, : len(groups)])
    origin = bind[0].copy()
    verts, bind = verts - origin, bind - origin
    K = int((dense > 1e-6).sum(1).max())
    skin_joints = np.argsort(-dense, axis=1)[:, :K]
    skin_weights = np.take_along_axis(dense, skin_joints, 1)
    skin_weights /= skin_weights.sum(1, keepdims=True)
    C = np.broadcast_to(np.eye(3), (NUM_JOINTS, 3, 3)).copy()
    ankle_z = bind[[JOINT_INDEX["L_Ankle"], JOINT_INDEX["R_Ankle"]], 2].mean()
    sole = float(ankle_z - verts[:, 2].min())
    head = bind[JOINT_INDEX["Head"]]
    eyes = np.array([verts[:, 0].max() - 0.01, 0.0, head[2] + 0.06]) - head  # estimate: no eye labels
    return RiggedBody(
        name=kind, shape={f"beta{i}": float(v) for i, v in enumerate(betas)},
        faces=np.asarray(model.faces, dtype=np.int32), bind_vertices=verts, bind_joints=bind,
        canonical_rotations=C, skin_joints=skin_joints.astype(np.int32), skin_weights=skin_weights,
        skeleton=Skeleton(offsets_from_rest(bind)), sole_height=sole, eyes_in_head=eyes,
        joint_depth=joint_depths(verts, bind, dense),
        surface=surface_coords(verts, bind, dense, np.zeros(len(verts), np.int8), sole),
    )  # fmt: skip


def smpl_body(kind: str, model_path: str | Path | None, shape: dict[str, float] | None = None) -> RiggedBody:
    """SMPL or SMPL-X (``kind``) from the user's model files at ``model_path`` (file or folder)."""
    if model_path is None:
        raise InputError(None, f"--body {kind} needs --body-model: the path of your own {kind.upper()} model files")
    path = Path(model_path)
    if not path.exists():
        raise InputError(path, f"{kind.upper()} model file or folder not found")
    betas = tuple(float((shape or {}).get(f"beta{i}", 0.0)) for i in range(10))
    return _build(kind, str(path), betas)
