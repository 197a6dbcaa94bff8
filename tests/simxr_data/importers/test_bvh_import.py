"""CMU BVH import against the BVH's own forward kinematics (real files in ../shared)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from simxr_data.importers.bvh import read_bvh
from simxr_data.importers.bvh_retarget import BVH_TO_WORLD, import_bvh_clip
from simxr_data.skeleton import DEFAULT_SKELETON
from simxr_data.skeleton import JOINT_INDEX as J

CMU = Path(__file__).resolve().parents[4] / "shared" / "data" / "mocap" / "cmu"
CMU_FILES = sorted(CMU.glob("*.bvh"))
pytestmark = pytest.mark.skipif(not CMU_FILES, reason="../shared/data/mocap/cmu not present")

# Independent of the importer's tables: where each compared SMPL-24 joint sits
# in each convention, and the BVH unit in metres (from SKELETONS.tsv).
CORRESPONDENCE = {
    "cgspeed": {
        "unit": 0.056444,
        "pelvis": "Hips",
        "chest": "Spine1",
        "head": "Head",
        "L_Hip": "LeftUpLeg",
        "L_Knee": "LeftLeg",
        "L_Ankle": "LeftFoot",
        "R_Hip": "RightUpLeg",
        "R_Knee": "RightLeg",
        "R_Ankle": "RightFoot",
        "L_Shoulder": "LeftArm",
        "L_Elbow": "LeftForeArm",
        "L_Wrist": "LeftHand",
        "R_Shoulder": "RightArm",
        "R_Elbow": "RightForeArm",
        "R_Wrist": "RightHand",
    },
    "poser": {
        "unit": 0.01,
        "pelvis": "hip",
        "chest": "chest",
        "head": "head",
        "L_Hip": "lThigh",
        "L_Knee": "lShin",
        "L_Ankle": "lFoot",
        "R_Hip": "rThigh",
        "R_Knee": "rShin",
        "R_Ankle": "rFoot",
        "L_Shoulder": "lShldr",
        "L_Elbow": "lForeArm",
        "L_Wrist": "lHand",
        "R_Shoulder": "rShldr",
        "R_Elbow": "rForeArm",
        "R_Wrist": "rHand",
    },
}
# Comparison tree: (joint, parent in the tree); the root joints (SMPL Pelvis,
# BVH Hips / hip) correspond by definition. "hipmid" is the hips' midpoint.
TREE = [
    ("L_Hip", "hipmid"),
    ("R_Hip", "hipmid"),
    ("L_Knee", "L_Hip"),
    ("R_Knee", "R_Hip"),
    ("L_Ankle", "L_Knee"),
    ("R_Ankle", "R_Knee"),
    ("chest", "pelvis"),
    ("L_Shoulder", "chest"),
    ("R_Shoulder", "chest"),
    ("L_Elbow", "L_Shoulder"),
    ("R_Elbow", "R_Shoulder"),
    ("L_Wrist", "L_Elbow"),
    ("R_Wrist", "R_Elbow"),
    ("Head", "chest"),
]
COMPARED = [f"{s}_{j}" for j in ("Hip", "Knee", "Ankle", "Shoulder", "Elbow", "Wrist") for s in "LR"] + ["Head"]


def _bvh_world_positions(path: Path, table: dict) -> dict[str, np.ndarray]:
    motion = read_bvh(path)
    pos, _ = motion.forward_kinematics()
    pos = pos[1:] @ BVH_TO_WORLD.T * table["unit"]  # frame 0 is the reference pose
    name = {k: v for k, v in table.items() if k != "unit"}
    out = {k: pos[:, motion.skeleton.index(v)] for k, v in name.items() if k != "head"}
    out["Head"] = pos[:, motion.skeleton.index(table["head"])]
    out["hipmid"] = 0.5 * (out["L_Hip"] + out["R_Hip"])
    return out


def _smpl_anchor_positions(positions: np.ndarray) -> dict[str, np.ndarray]:
    out = {k: positions[..., J[k], :] for k in COMPARED}
    out["chest"] = positions[..., J["Chest"], :]
    out["pelvis"] = positions[..., J["Pelvis"], :]
    out["hipmid"] = 0.5 * (out["L_Hip"] + out["R_Hip"])
    return out


@pytest.mark.parametrize("path", CMU_FILES, ids=[p.stem for p in CMU_FILES])
def test_cmu_clip_matches_bvh_kinematics(path: Path):
    """Retargeted joints follow the BVH's own FK, bone lengths aside.

    How the bone-length difference is allowed for: each compared joint's
    expected position is its tree parent's retargeted position plus the
    SMPL-24 rest length of that edge along the BVH's direction at that frame
    (directions scaled to SMPL-24 lengths, per bone). What stays constant in
    the body's frame (the pelvis frame for the legs and the chest, the chest
    frame above; it comes from different rest proportions, e.g. where the
    skull base sits over the shoulders) is removed by subtracting its median;
    the mean distance must then be < 3 cm for every compared joint. A wrong
    joint map, side swap or axis order moves joints by decimetres and fails.
    """
    clip = import_bvh_clip(path, fps=None)  # native 120 fps: same frames as the BVH
    convention = "poser" if clip.metadata["convention"].startswith("poser") else "cgspeed"
    start = clip.metadata.get("frame_offset", 0)  # lead-in frames the importer trimmed
    bvh = {k: v[start:] for k, v in _bvh_world_positions(path, CORRESPONDENCE[convention]).items()}
    pos, rot = clip.global_transforms()
    assert pos.shape[0] == bvh["hipmid"].shape[0]
    smpl = _smpl_anchor_positions(pos)
    rest = _smpl_anchor_positions(DEFAULT_SKELETON.rest_positions())

    expected = {}
    for joint, parent in TREE:
        direction = bvh[joint] - bvh[parent]
        direction /= np.linalg.norm(direction, axis=-1, keepdims=True)
        expected[joint] = smpl[parent] + np.linalg.norm(rest[joint] - rest[parent]) * direction

    errors = {}
    for joint in COMPARED + ["chest"]:
        lower = joint == "chest" or joint[2:] in ("Hip", "Knee", "Ankle")
        frame = rot[:, J["Pelvis"]] if lower else rot[:, J["Chest"]]
        local = np.einsum("tji,tj->ti", frame, smpl[joint] - expected[joint])
        errors[joint] = np.linalg.norm(local - np.median(local, axis=0), axis=-1).mean()
    worst = max(errors, key=errors.get)
    assert errors[worst] < 0.03, f"{worst}: {errors[worst] * 100:.1f} cm mean ({path.name})"

    # The root follows the BVH's hips (scaled by the leg-length ratio): the
    # horizontal path must match in shape.
    travel_bvh = np.linalg.norm(np.diff(bvh["hipmid"][:, :2], axis=0), axis=-1).sum()
    travel_smpl = np.linalg.norm(np.diff(smpl["hipmid"][:, :2], axis=0), axis=-1).sum()
    assert travel_smpl == pytest.approx(travel_bvh, rel=0.35)


@pytest.mark.parametrize("path", CMU_FILES, ids=[p.stem for p in CMU_FILES])
def test_cmu_clip_is_grounded_and_plausible(path: Path):
    clip = import_bvh_clip(path)
    assert clip.fps == 30.0
    pos, rot = clip.global_transforms()
    soles = DEFAULT_SKELETON.sole_positions(pos, rot)[..., 2]
    assert abs(soles.min()) <= 0.03
    jumps = np.linalg.norm(np.diff(pos, axis=0), axis=-1)
    assert jumps.max() < 0.5
    # Standing head height: the upper range of the head's height over the
    # frames with a foot on the ground (clips also crouch, sit and bend over).
    grounded = soles.min(axis=1) < 0.05
    assert 1.4 <= np.percentile(pos[grounded, J["Head"], 2], 95) <= 2.0
