"""The default body: Anny (NAVER, Apache-2.0 code, CC0 MakeHuman assets), retargeted to SMPL-24.

The retarget, stated once:

* **Axes.** Anny's frame is Z up with the body facing -y and its left towards
  +x; ours faces +x with the left towards +y, so ``x_ours = R_OURS_ANNY x_anny``
  (a quarter turn about z).
* **Joints.** Each SMPL-24 joint is the head of one Anny bone
  (:data:`JOINT_BONES`; Toe and Hand are the mean of the four/five toe or
  finger base bones). Every Anny bone belongs to one joint's *segment*: toe bones
  to the Toe, finger bones 2-5 to the Hand, the thumb to the Wrist, every other
  bone to its nearest ancestor-or-self that is a joint bone (so the twist bones
  upperleg02 / lowerarm02 follow the Hip / Elbow, spine03 the Torso, neck02-03
  the Neck, the eyes the Head). Merging the bone weights of a segment gives 24
  skinning weights per vertex; the segments move rigidly with their joints.
* **Rest pose.** Anny's bind pose is an A-pose. The SMPL-24 rest pose (every
  local rotation identity) is a T-pose, which is what the motion data means, so
  each limb segment (thorax, upper arm, forearm, hand, thigh, shin) is swung by
  the smallest rotation C_j that points it along the PHC mean-shape SMPL bone
  direction (:data:`~simxr_data.skeleton.PHC_MEAN_OFFSETS`); trunk, neck, head
  and feet keep Anny's own posture (upright, looking ahead, soles flat).
* **Skeleton.** The label skeleton's offsets are the joint positions of this
  rest pose: the labels are the skeleton the mesh is posed with.

First construction of the Anny model builds its cache in ~/.cache/anny (about
two minutes); later ones load it (about two seconds).
"""

from __future__ import annotations

import functools
import re
import sys
import warnings
from importlib import resources
from pathlib import Path

import numpy as np
import PIL.Image
import yaml

from ..rotations import swing_rotation
from ..skeleton import JOINT_INDEX, JOINT_NAMES, NUM_JOINTS, PHC_MEAN_OFFSETS, Skeleton
from .model import (
    SURFACE_EYE,
    SURFACE_INNER,
    RiggedBody,
    offsets_from_rest,
    rest_from_bind,
)
from .skinning import rest_vertices
from .surface import joint_depths, surface_coords

R_OURS_ANNY = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])

#: Anny's phenotype parameters (all in [0, 1]) of the fixed default body: Anny's
#: defaults except the age, set to Anny's young-adult anchor (2/3; 0.5 lies between
#: child and young adult), and the height lowered to give a 1.75 m tall body.
DEFAULT_PHENOTYPES: dict[str, float] = {
    "gender": 0.5,
    "age": 2.0 / 3.0,
    "muscle": 0.5,
    "weight": 0.5,
    "height": 0.42,
    "proportions": 0.5,
}
#: ranges of --randomize-shape (uniform per sequence): adults of either gender
PHENOTYPE_RANGES: dict[str, tuple[float, float]] = {
    "gender": (0.0, 1.0),
    "age": (0.55, 0.95),
    "muscle": (0.2, 0.8),
    "weight": (0.2, 0.8),
    "height": (0.0, 1.0),
    "proportions": (0.2, 0.8),
}

_SIDES = ("L", "R")
JOINT_BONES: dict[str, tuple[str, ...]] = {
    "Pelvis": ("root",),
    "Torso": ("spine04",),
    "Spine": ("spine02",),
    "Chest": ("spine01",),
    "Neck": ("neck01",),
    "Head": ("head",),
}
for _s in _SIDES:
    JOINT_BONES.update(
        {
            f"{_s}_Hip": (f"upperleg01.{_s}",),
            f"{_s}_Knee": (f"lowerleg01.{_s}",),
            f"{_s}_Ankle": (f"foot.{_s}",),
            f"{_s}_Toe": tuple(f"toe{k}-1.{_s}" for k in range(1, 6)),
            f"{_s}_Thorax": (f"clavicle.{_s}",),
            f"{_s}_Shoulder": (f"upperarm01.{_s}",),
            f"{_s}_Elbow": (f"lowerarm01.{_s}",),
            f"{_s}_Wrist": (f"wrist.{_s}",),
            f"{_s}_Hand": tuple(f"finger{k}-1.{_s}" for k in range(2, 6)),
        }
    )
#: limb segments swung to the PHC bone direction: joint -> the child it points at
SWUNG: dict[str, str] = {}
for _s in _SIDES:
    SWUNG.update(
        {
            f"{_s}_Hip": f"{_s}_Knee",
            f"{_s}_Knee": f"{_s}_Ankle",
            f"{_s}_Thorax": f"{_s}_Shoulder",
            f"{_s}_Shoulder": f"{_s}_Elbow",
            f"{_s}_Elbow": f"{_s}_Wrist",
            f"{_s}_Wrist": f"{_s}_Hand",
        }
    )
_SEGMENTATION = {
    "eye_front.L": SURFACE_EYE,
    "eye_front.R": SURFACE_EYE,
    "eye_back.L": SURFACE_EYE,
    "eye_back.R": SURFACE_EYE,
    "eye_cavity.L": SURFACE_INNER,
    "eye_cavity.R": SURFACE_INNER,
    "mouth_cavity": SURFACE_INNER,
    "tongue": SURFACE_INNER,
}


def anny_cache_ready() -> bool:
    """Whether Anny's one-time cache (built on first use, in ~/.cache/anny) is there."""
    from anny.paths import get_anny_cache_path

    where = get_anny_cache_path()
    return where.is_dir() and any(p.is_file() for p in where.rglob("*"))


@functools.lru_cache(maxsize=1)
def anny_model():
    """The Anny model (dense LBS, float64), built once per process. The first use on a
    machine builds Anny's cache (about two minutes; said on stderr, as it is silent)."""
    import anny

    if not anny_cache_ready():
        from anny.paths import get_anny_cache_path

        print(
            f"preparing the Anny body model: done once on this machine (about 2 minutes), then cached in "
            f"{get_anny_cache_path()}",
            file=sys.stderr,
            flush=True,
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return anny.Anny(skinning_method="lbs")


def sample_phenotypes(rng: np.random.Generator) -> dict[str, float]:
    """Random adult phenotypes (uniform in :data:`PHENOTYPE_RANGES`)."""
    return {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in PHENOTYPE_RANGES.items()}


def bone_groups(bone_labels: list[str], bone_parents: list[int]) -> np.ndarray:
    """The SMPL-24 joint whose segment each Anny bone belongs to, [B] (see module doc)."""
    joint_of_bone = {}
    for name, bones in JOINT_BONES.items():
        if len(bones) == 1:
            joint_of_bone[bones[0]] = JOINT_INDEX[name]
    groups = np.full(len(bone_labels), -1)
    for b, label in enumerate(bone_labels):
        side = label[-1] if label[-2:] in (".L", ".R") else ""
        if label.startswith("toe"):
            groups[b] = JOINT_INDEX[f"{side}_Toe"]
        elif re.match(r"finger[2-5]-", label):
            groups[b] = JOINT_INDEX[f"{side}_Hand"]
        else:
            a = b
            while bone_labels[a] not in joint_of_bone:
                a = bone_parents[a]
            groups[b] = joint_of_bone[bone_labels[a]]
    return groups


def canonical_rotations(bind_joints: np.ndarray) -> np.ndarray:
    """C_j [24, 3, 3]: identity, or the swing of a limb segment onto the PHC direction."""
    C = np.broadcast_to(np.eye(3), (NUM_JOINTS, 3, 3)).copy()
    for name, child in SWUNG.items():
        j, c = JOINT_INDEX[name], JOINT_INDEX[child]
        C[j] = swing_rotation(bind_joints[c] - bind_joints[j], PHC_MEAN_OFFSETS[c])
    return C


def _vertex_segmentation(model, num_vertices: int) -> np.ndarray:
    """Per-vertex surface class from Anny's UV body-part segmentation image."""
    seg_dir = Path(str(resources.files("anny"))) / "data" / "segmentation"
    image = np.asarray(PIL.Image.open(seg_dir / "body_parts_segmentation.png").convert("RGB"))
    colours = yaml.safe_load((seg_dir / "body_parts_segmentation.yaml").read_text())["colors"]
    uv = model.texture_coordinates.detach().cpu().numpy()
    tri_uv = uv[model.face_texture_coordinate_indices.cpu().numpy()].mean(axis=1)
    h, w = image.shape[:2]
    u = np.clip(np.round(tri_uv[:, 0] * w).astype(int), 0, w - 1)
    v = np.clip(np.round((1 - tri_uv[:, 1]) * h).astype(int), 0, h - 1)
    face_colour = image[v, u]
    out = np.zeros(num_vertices, dtype=np.int8)
    faces = model.faces.cpu().numpy()
    for label, cls in _SEGMENTATION.items():
        hit = np.all(face_colour == np.asarray(colours[label]), axis=-1)
        out[np.unique(faces[hit])] = cls
    return out


@functools.lru_cache(maxsize=16)
def _build(phenotype_items: tuple[tuple[str, float], ...]) -> RiggedBody:
    import torch

    model = anny_model()
    phenotypes = dict(phenotype_items)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the same bits in every process, whatever its thread count
    try:
        with torch.no_grad():
            out = model(None, phenotype_kwargs=phenotypes)
    finally:
        torch.set_num_threads(threads)
    verts = out["rest_vertices"][0].cpu().numpy() @ R_OURS_ANNY.T
    heads = out["rest_bone_heads"][0].cpu().numpy() @ R_OURS_ANNY.T
    labels = list(model.bone_labels)
    bind_joints = np.stack([heads[[labels.index(b) for b in JOINT_BONES[n]]].mean(0) for n in JOINT_NAMES])
    origin = bind_joints[0].copy()
    verts, heads, bind_joints = verts - origin, heads - origin, bind_joints - origin

    groups = bone_groups(labels, list(model.bone_parents))
    w = model.vertex_bone_weights.cpu().numpy()
    idx = model.vertex_bone_indices.cpu().numpy()
    dense = np.zeros((len(verts), NUM_JOINTS))
    np.add.at(dense, (np.arange(len(verts))[:, None], groups[idx]), w)
    K = int((dense > 0).sum(1).max())
    skin_joints = np.argsort(-dense, axis=1)[:, :K]
    skin_weights = np.take_along_axis(dense, skin_joints, 1)
    skin_weights /= skin_weights.sum(1, keepdims=True)

    C = canonical_rotations(bind_joints)
    rest = rest_from_bind(bind_joints, C)
    skeleton = Skeleton(offsets_from_rest(rest))
    faces = model.get_triangular_faces().cpu().numpy().astype(np.int32)
    body = RiggedBody(
        name="anny",
        shape=phenotypes,
        faces=faces,
        bind_vertices=verts,
        bind_joints=bind_joints,
        canonical_rotations=C,
        skin_joints=skin_joints.astype(np.int32),
        skin_weights=skin_weights,
        skeleton=skeleton,
        sole_height=0.0,
        eyes_in_head=np.zeros(3),
        joint_depth=np.zeros(NUM_JOINTS),
        surface=None,  # filled below from the rest-pose mesh
        extras={
            "bone_labels": labels,
            "bone_groups": groups,
            "origin_anny": R_OURS_ANNY.T @ origin,
            "phenotype_kwargs": phenotypes,
        },
    )
    rest_verts = rest_vertices(body)
    feet = np.isin(np.argmax(dense, 1), [JOINT_INDEX[n] for n in ("L_Ankle", "L_Toe", "R_Ankle", "R_Toe")])
    ankle_z = rest[[JOINT_INDEX["L_Ankle"], JOINT_INDEX["R_Ankle"]], 2].mean()
    sole_height = float(ankle_z - rest_verts[feet, 2].min())
    segmentation = _vertex_segmentation(model, len(verts))
    eyes = rest_verts[segmentation == SURFACE_EYE]
    # the pupils' midpoint: the eyes' centre laterally and vertically, their front in x
    eyes_point = np.array([eyes[:, 0].max(), eyes[:, 1].mean(), eyes[:, 2].mean()])
    surface = surface_coords(rest_verts, rest, dense, segmentation, sole_height)
    object.__setattr__(body, "sole_height", sole_height)
    object.__setattr__(body, "eyes_in_head", eyes_point - rest[JOINT_INDEX["Head"]])
    object.__setattr__(body, "joint_depth", joint_depths(rest_verts, rest, dense))
    object.__setattr__(body, "surface", surface)
    return body


def anny_body(phenotypes: dict[str, float] | None = None) -> RiggedBody:
    """The Anny body at ``phenotypes`` (default :data:`DEFAULT_PHENOTYPES`), cached per shape."""
    full = dict(DEFAULT_PHENOTYPES)
    full.update(phenotypes or {})
    unknown = set(full) - set(DEFAULT_PHENOTYPES)
    if unknown:
        raise ValueError(f"unknown Anny phenotypes {sorted(unknown)}; known: {sorted(DEFAULT_PHENOTYPES)}")
    return _build(tuple(sorted((k, round(float(v), 6)) for k, v in full.items())))
