"""Optional SMPL / SMPL-X bodies, through the ``smplx`` package and the user's own model files.

Never shipped, never required: only ``--body smpl|smplx --body-model PATH``
gets here. SMPL's 24 joints are SMPL-24 (in SMPL's order, mapped to ours
below); SMPL-X's first 22 are the same body joints, its middle-finger base
joints stand in for the hands, and every finger, jaw and eye joint is merged
into its hand or head segment (:data:`SMPLX_HANDS`, :func:`_groups_smplx`).
SMPL's bind pose is already the T-pose, so C_j = I. Axes: SMPL is Y up
facing +z with its left at +x, ours is Z up facing +x with the left at +y.
Model files are read without running code from them (:mod:`.model_pickle`).
"""

from __future__ import annotations

import functools
import tempfile
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..skeleton import JOINT_INDEX, NUM_JOINTS, Skeleton
from .model import RiggedBody, offsets_from_rest
from .model_pickle import numeric_arrays, read_model_file
from .surface import joint_depths, surface_coords

R_OURS_SMPL = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: SMPL joint order -> our joint names
SMPL_ORDER = (
    "Pelvis",
    "L_Hip",
    "R_Hip",
    "Torso",
    "L_Knee",
    "R_Knee",
    "Spine",
    "L_Ankle",
    "R_Ankle",
    "Chest",
    "L_Toe",
    "R_Toe",
    "Neck",
    "L_Thorax",
    "R_Thorax",
    "Head",
    "L_Shoulder",
    "R_Shoulder",
    "L_Elbow",
    "R_Elbow",
    "L_Wrist",
    "R_Wrist",
    "L_Hand",
    "R_Hand",
)
#: SMPL-X's 55 joints: 0-21 SMPL's body joints (SMPL_ORDER[:22]), 22 jaw, 23 / 24 left / right eye (eyeball
#: centres), then 15 finger joints per hand, left (25-39) then right (40-54), each index1-3, middle1-3, pinky1-3,
#: ring1-3, thumb1-3. The middle1 joints (middle finger bases) are our hands:
SMPLX_HANDS = {"L_Hand": 28, "R_Hand": 43}
SMPLX_EYES = (23, 24)
EYEBALL_RADIUS_M = 0.012  # the pupils lie this far in front of the eye joints (estimate)


def _groups_smplx() -> np.ndarray:
    """Segment (our joint index) of each of SMPL-X's 55 joints, [55]: the body joints their own, the jaw and
    eyes the Head's, each hand's 15 finger joints its L_Hand / R_Hand."""
    groups = [JOINT_INDEX[n] for n in SMPL_ORDER[:22]] + [JOINT_INDEX["Head"]] * 3
    return np.array(groups + [JOINT_INDEX["L_Hand"]] * 15 + [JOINT_INDEX["R_Hand"]] * 15)


@functools.lru_cache(maxsize=8)
def _build(kind: str, path: str, betas: tuple[float, ...]) -> RiggedBody:
    try:
        import smplx
        import torch
    except ImportError:
        raise InputError(path, "--body smpl/smplx needs the 'smplx' package (pip install smplx)") from None
    file = model_file(kind, Path(path))
    data = read_model_file(file)  # never smplx's own unrestricted pickle.load / np.load(allow_pickle=True)
    try:  # the class is the user's --body, not guessed from the file's name as smplx.create does
        if kind == "smpl":
            model = smplx.SMPL(str(file), data_struct=smplx.utils.Struct(**data), num_betas=max(10, len(betas)))
        else:  # smplx.SMPLX reads its file itself: give it a pickle-free copy of the arrays
            with tempfile.TemporaryDirectory(prefix="simxr-smplx-") as tmp:
                clean = Path(tmp) / "SMPLX_NEUTRAL.npz"
                np.savez(clean, **numeric_arrays(data))
                model = smplx.SMPLX(str(clean), ext="npz", num_betas=max(10, len(betas)), gender="neutral")
    except Exception as exc:  # noqa: BLE001 - smplx raises assorted errors for bad files
        raise InputError(file, f"cannot load the {kind} model: {exc}") from None
    if len(model.parents) != (24 if kind == "smpl" else 55):
        raise InputError(file, f"not a {kind.upper()} model: it has {len(model.parents)} joints")
    b = torch.zeros(1, model.num_betas)
    b[0, : len(betas)] = torch.tensor(betas)
    with torch.no_grad():
        out = model(betas=b, return_verts=True)
    verts = out.vertices[0].numpy() @ R_OURS_SMPL.T
    joints_all = out.joints[0].numpy() @ R_OURS_SMPL.T
    weights = model.lbs_weights.numpy()
    if kind == "smpl":
        groups = np.array([JOINT_INDEX[n] for n in SMPL_ORDER])
        bind = np.zeros((NUM_JOINTS, 3))
        bind[groups] = joints_all[:24]
    else:
        groups = _groups_smplx()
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
    if kind == "smpl":  # estimate: SMPL has no eye labels
        eyes = np.array([verts[:, 0].max() - 0.01, 0.0, head[2] + 0.06]) - head
    else:
        eyes = joints_all[list(SMPLX_EYES)].mean(0) - origin + [EYEBALL_RADIUS_M, 0.0, 0.0] - head
    return RiggedBody(
        name=kind,
        shape={f"beta{i}": float(v) for i, v in enumerate(betas)},
        faces=np.asarray(model.faces, dtype=np.int32),
        bind_vertices=verts,
        bind_joints=bind,
        canonical_rotations=C,
        skin_joints=skin_joints.astype(np.int32),
        skin_weights=skin_weights,
        skeleton=Skeleton(offsets_from_rest(bind)),
        sole_height=sole,
        eyes_in_head=eyes,
        joint_depth=joint_depths(verts, bind, dense),
        surface=surface_coords(verts, bind, dense, np.zeros(len(verts), np.int8), sole),
    )


def model_file(kind: str, path: Path) -> Path:
    """The model file of ``kind`` at ``path``: the file itself, or in a folder
    ``<KIND>_NEUTRAL.npz|pkl`` directly inside it or in its ``<kind>/`` subfolder
    (smplx's own layout)."""
    if path.is_file():
        if path.suffix not in (".npz", ".pkl"):
            raise InputError(path, f"a {kind.upper()} model file is a .npz or .pkl file")
        return path
    names = [f"{kind.upper()}_NEUTRAL{ext}" for ext in (".npz", ".pkl")]
    for candidate in [path / n for n in names] + [path / kind / n for n in names]:
        if candidate.is_file():
            return candidate
    raise InputError(path, f"no {' or '.join(names)} in this folder or in its {kind}/ subfolder")


def smpl_body(kind: str, model_path: str | Path | None, shape: dict[str, float] | None = None) -> RiggedBody:
    """SMPL or SMPL-X (``kind``) from the user's model files at ``model_path`` (file or folder)."""
    if model_path is None:
        raise InputError(None, f"--body {kind} needs --body-model: the path of your own {kind.upper()} model files")
    path = Path(model_path)
    if not path.exists():
        raise InputError(path, f"{kind.upper()} model file or folder not found")
    betas = tuple(float((shape or {}).get(f"beta{i}", 0.0)) for i in range(10))
    return _build(kind, str(path), betas)
