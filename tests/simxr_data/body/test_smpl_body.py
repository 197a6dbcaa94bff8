"""The optional SMPL / SMPL-X bodies (``--body smpl|smplx --body-model FILE``) through the real ``smplx``.

SMPL's and SMPL-X's model files cannot be shipped or downloaded here, so the
test writes model files of their formats (SMPL: a pickled dict of v_template,
shapedirs, posedirs, J_regressor, weights, kintree_table, f; SMPL-X: an .npz of
the same for 55 joints plus hand PCA and face landmarks) whose mesh is Anny's
rest mesh moved to SMPL's axes (Y up, facing +z, left at +x) and re-weighted to
SMPL's 24 or SMPL-X's 55 joints. Everything downstream - smplx's loading and
forward pass, the axis change, the joint mapping, posing, rendering - is the
real code.
"""

from __future__ import annotations

import pickle
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import nnls

smplx = pytest.importorskip("smplx")

from simxr_data.body import load_body, pose_body
from simxr_data.body.skinning import rest_vertices
from simxr_data.body.smpl_body import R_OURS_SMPL, SMPL_ORDER, SMPLX_HANDS
from simxr_data.builtin.generator import generate_clip
from simxr_data.errors import InputError
from simxr_data.skeleton import JOINT_INDEX, JOINT_NAMES, PARENTS


def _regressor(vertices: np.ndarray, joint: np.ndarray) -> np.ndarray:
    """Non-negative weights summing to 1 over nearby vertices that reproduce ``joint``."""
    order = np.argsort(np.linalg.norm(vertices - joint, axis=1))
    for k in (50, 200, 800, 3200):
        ids = order[:k]
        A = np.vstack([vertices[ids].T, np.ones(k)])
        w, residual = nnls(A, np.append(joint, 1.0))
        if residual < 1e-6:
            out = np.zeros(len(vertices))
            out[ids] = w
            return out
    raise AssertionError("joint outside the mesh")


def _smpl_family_model(
    joints: np.ndarray, parents: list[int], weights: np.ndarray, num_shape: int = 10, shapedirs=None
) -> dict[str, np.ndarray]:
    """The arrays SMPL and SMPL-X model files share, in SMPL's axes: Anny's rest mesh (v_template, f), skinning
    ``weights`` [V, J], a J_regressor that reproduces ``joints`` [J, 3] (rest pose, our axes, m), the kintree of
    ``parents`` [J], zero pose blendshapes and ``shapedirs(v_smpl, j_smpl)`` -> [V, 3, num_shape] (default zero)."""
    anny = load_body("anny", None, None)
    v_smpl = rest_vertices(anny) @ R_OURS_SMPL  # rows: ours = R smpl  ->  smpl = R^T ours
    j_smpl = joints @ R_OURS_SMPL
    V, J = len(v_smpl), len(j_smpl)
    return {
        "v_template": v_smpl,
        "f": anny.faces.astype(np.int64),
        "weights": weights,
        "J_regressor": np.stack([_regressor(v_smpl, j) for j in j_smpl]),
        "kintree_table": np.array([parents, list(range(J))], dtype=np.int64),
        "shapedirs": np.zeros((V, 3, num_shape), np.float32) if shapedirs is None else shapedirs(v_smpl, j_smpl),
        "posedirs": np.zeros((V, 3, 9 * (J - 1)), np.float32),
    }


def write_smpl_like_model(path: Path, shapedirs=None) -> Path:
    """An SMPL-format model file of Anny's rest mesh; ``shapedirs(v_smpl, j_smpl)`` -> [V, 3, 10]
    gives it a shape space (default: none)."""
    anny = load_body("anny", None, None)
    order = [JOINT_INDEX[n] for n in SMPL_ORDER]
    parents = [-1] + [order.index(PARENTS[order[i]]) for i in range(1, 24)]
    model = _smpl_family_model(
        anny.skeleton.rest_positions()[order], parents, anny.dense_weights()[:, order], shapedirs=shapedirs
    )
    with open(path, "wb") as f:
        pickle.dump(model, f)
    return path


#: Anny's finger number (MakeHuman's: 1 thumb, 2 index, 3 middle, 4 ring, 5 pinky) of SMPL-X's fingers, in
#: SMPL-X's order (index, middle, pinky, ring, thumb; three joints each, base first)
ANNY_FINGERS = (2, 3, 5, 4, 1)


def _anny_rest_bone_heads(anny) -> np.ndarray:
    """Anny's bone heads [B, 3] in the rest (T-) pose, our axes, pelvis at the origin (m): each moves rigidly
    with its bone's segment, from Anny's own rest (our bind) pose."""
    import torch

    from simxr_data.body.anny_body import R_OURS_ANNY, anny_model

    with torch.no_grad():
        out = anny_model()(None, phenotype_kwargs=anny.extras["phenotype_kwargs"])
    bind = out["rest_bone_heads"][0].numpy() @ R_OURS_ANNY.T - R_OURS_ANNY @ anny.extras["origin_anny"]
    g = anny.extras["bone_groups"]
    C = anny.canonical_rotations[g]
    return anny.skeleton.rest_positions()[g] + np.einsum("bij,bj->bi", C, bind - anny.bind_joints[g])


def write_smplx_like_model(path: Path) -> Path:
    """An SMPL-X-format model file (.npz) of Anny's rest mesh, with SMPL-X's 55 joints (see ``smpl_body``).

    Joints 0-21 are Anny's SMPL-24 body joints; the finger and eye joints are the heads of Anny's finger and eye
    bones (the finger joints pulled 10% towards their hand's middle1: Anny's pinky bases touch the skin), skinned
    with those bones' weights (Anny's metacarpals stay with the wrist); the jaw, which Anny lacks, sits 3 cm in
    front of and 2 cm below the Head joint and takes the head's vertices in front of and below it.
    Besides SMPL's arrays: 300 shape + 100 expression columns of shapedirs, 486 pose blendshapes (all zero), hand
    PCA (identity components, zero means) and 51 face landmarks (lmk_faces_idx / lmk_bary_coords; the dynamic
    contour landmarks are only read with use_face_contour).
    """
    from simxr_data.body.anny_body import anny_model

    anny = load_body("anny", None, None)
    labels, groups = anny.extras["bone_labels"], anny.extras["bone_groups"]
    rest = anny.skeleton.rest_positions()
    # the SMPL-X joint of each Anny bone: finger k-i (i = 1..3 from the base) and eye bones their own joint,
    # every other bone its SMPL-24 segment's (a body joint: the finger bones were SMPL's Hand segments)
    smplx_joint = np.array([SMPL_ORDER.index(JOINT_NAMES[g]) for g in groups])
    for b, label in enumerate(labels):
        if m := re.fullmatch(r"finger(\d)-(\d)\.([LR])", label):
            smplx_joint[b] = 25 + 15 * (m[3] == "R") + 3 * ANNY_FINGERS.index(int(m[1])) + int(m[2]) - 1
        elif label in ("eye.L", "eye.R"):
            smplx_joint[b] = 23 if label == "eye.L" else 24
    own_bone = smplx_joint >= 23
    assert (smplx_joint[~own_bone] < 22).all() and len(set(smplx_joint[own_bone])) == 32
    joints = np.zeros((55, 3))
    joints[:22] = rest[[JOINT_INDEX[n] for n in SMPL_ORDER[:22]]]
    joints[22] = rest[JOINT_INDEX["Head"]] + [0.03, 0.0, -0.02]  # jaw
    joints[smplx_joint[own_bone]] = _anny_rest_bone_heads(anny)[own_bone]
    middle1 = np.repeat(list(SMPLX_HANDS.values()), 15)
    joints[25:] += 0.1 * (joints[middle1] - joints[25:])
    wrists = [20, 21]  # left, right
    parents = [-1] + [SMPL_ORDER.index(JOINT_NAMES[PARENTS[JOINT_INDEX[n]]]) for n in SMPL_ORDER[1:22]]
    parents += [15, 15, 15] + [i - 1 if (i - 25) % 3 else wrists[i >= 40] for i in range(25, 55)]
    model = anny_model()
    idx, w = model.vertex_bone_indices.numpy(), model.vertex_bone_weights.numpy()
    weights = np.zeros((len(idx), 55))
    np.add.at(weights, (np.arange(len(idx))[:, None], smplx_joint[idx]), w)
    v = rest_vertices(anny)
    chin = (v[:, 0] > joints[22, 0]) & (v[:, 2] < joints[22, 2])
    weights[chin, 22], weights[chin, 15] = weights[chin, 15], 0.0
    arrays = _smpl_family_model(joints, parents, weights, num_shape=400)
    face = np.flatnonzero(weights[anny.faces, 15].min(1) > 0.99)
    front = face[np.argsort(-v[anny.faces[face], 0].mean(1))[:51]]
    arrays.update(
        hands_componentsl=np.eye(45),
        hands_componentsr=np.eye(45),
        hands_meanl=np.zeros(45),
        hands_meanr=np.zeros(45),
        lmk_faces_idx=front,
        lmk_bary_coords=np.full((51, 3), 1 / 3),
    )
    np.savez_compressed(path, **arrays)
    return path


@pytest.fixture(scope="module")
def smpl_file(tmp_path_factory) -> Path:
    return write_smpl_like_model(tmp_path_factory.mktemp("smpl") / "SMPL_NEUTRAL.pkl")


@pytest.fixture(scope="module")
def smplx_file(tmp_path_factory) -> Path:
    return write_smplx_like_model(tmp_path_factory.mktemp("smplx") / "SMPLX_NEUTRAL.npz")


@pytest.fixture(params=["smpl", "smplx"])
def model(request) -> tuple[str, Path]:
    """(kind, model file), for each kind."""
    return request.param, request.getfixturevalue(f"{request.param}_file")


def _file_arrays(kind: str, path: Path) -> dict[str, np.ndarray]:
    if kind == "smplx":
        return dict(np.load(path))
    with open(path, "rb") as f:
        return pickle.load(f)


def _file_joints(kind: str, path: Path) -> np.ndarray:
    """Our 24 joints [24, 3] as the model file defines them (its regressor on its template), our axes (m)."""
    data = _file_arrays(kind, path)
    joints = (data["J_regressor"] @ data["v_template"]) @ R_OURS_SMPL.T
    hands = SMPLX_HANDS if kind == "smplx" else {}
    return joints[[hands.get(n, SMPL_ORDER.index(n)) for n in JOINT_NAMES]]


def test_body_loads_in_our_axes(model):
    kind, path = model
    body = load_body(kind, None, path)
    anny = load_body("anny", None, None)
    assert body.name == kind
    # Z up, facing +x, left at +y: Anny's rest mesh again (pelvis at the origin) ...
    assert np.abs(body.bind_vertices - rest_vertices(anny)).max() < 1e-4
    # ... with the file's own skeleton: Anny's, except SMPL-X's hands (its middle finger bases)
    rest, expect = body.skeleton.rest_positions(), _file_joints(kind, path)
    assert np.abs((rest - rest[0]) - (expect - expect[0])).max() < 1e-4
    body_joints = [j for j, n in enumerate(JOINT_NAMES) if kind == "smpl" or n not in SMPLX_HANDS]
    assert np.abs(rest - anny.skeleton.rest_positions())[body_joints].max() < 1e-4
    assert rest[JOINT_INDEX["Head"], 2] > 0.4 and rest[JOINT_INDEX["L_Shoulder"], 1] > 0.1


def test_body_poses_with_its_own_skeleton(model):
    kind, path = model
    body = load_body(kind, None, path)
    posed = pose_body(body, generate_clip("walk", seed=0, duration=1.0))
    assert np.isfinite(posed.vertices).all()
    fk, _ = posed.clip.skeleton.forward_kinematics(posed.clip.root_translation, posed.clip.local_quats)
    assert np.abs(fk - posed.joints).max() < 1e-6  # labels = the skeleton the mesh is posed with
    # standing on the floor: the lowest vertex within 3 cm of z = 0
    assert np.abs(posed.vertices[..., 2].min(axis=1)).max() < 0.03


def test_smplx_fingers_jaw_and_eyes_move_with_hands_and_head(smplx_file):
    body = load_body("smplx", None, smplx_file)
    weights = _file_arrays("smplx", smplx_file)["weights"]
    segments = {"L_Hand": range(25, 40), "R_Hand": range(40, 55), "Head": [15, 22, 23, 24]}
    dense = body.dense_weights()
    posed = pose_body(body, generate_clip("walk", seed=0, duration=1.0))
    for name, cols in segments.items():
        j = JOINT_INDEX[name]
        assert np.abs(dense[:, j] - weights[:, cols].sum(1)).max() < 1e-5  # merged into our segment
        # a vertex of the fingers (jaw, eyes) alone moves rigidly with our segment
        only = np.flatnonzero(weights[:, [c for c in cols if c != 15]].sum(1) > 0.999)
        assert len(only) > 100
        rigid = np.einsum("tij,vj->tvi", posed.rotations[:, j], body.bind_vertices[only] - body.bind_joints[j])
        assert np.abs(posed.vertices[:, only] - (rigid + posed.joints[:, None, j])).max() < 1e-4
    # the eyes (pupils, 12 mm in front of SMPL-X's eye joints) within 5 mm of Anny's
    assert np.linalg.norm(body.eyes_in_head - load_body("anny", None, None).eyes_in_head) < 0.005


def test_smplx_rejects_an_smpl_file(smpl_file):
    with pytest.raises(InputError, match="24 joints|cannot load the smplx model"):
        load_body("smplx", None, smpl_file)


@pytest.mark.parametrize("layout", ["file", "folder", "smplx subfolder"])
def test_model_is_found_in_a_file_or_folder(smplx_file, tmp_path, layout):
    """--body-model may name the file, a folder holding it, or smplx's layout (<folder>/smplx/)."""
    from simxr_data.body.smpl_body import model_file

    where = {"file": tmp_path, "folder": tmp_path, "smplx subfolder": tmp_path / "smplx"}[layout]
    where.mkdir(exist_ok=True)
    (where / "SMPLX_NEUTRAL.npz").symlink_to(smplx_file)
    given = where / "SMPLX_NEUTRAL.npz" if layout == "file" else tmp_path
    assert model_file("smplx", given) == where / "SMPLX_NEUTRAL.npz"
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no SMPLX_NEUTRAL.npz or SMPLX_NEUTRAL.pkl"):
        model_file("smplx", tmp_path / "empty")


def test_render_with_smpl_family_body(model, tmp_path):
    from simxr_data.dataset import Dataset
    from simxr_data.render import RenderConfig, render_dataset

    kind, path = model
    cfg = RenderConfig(
        out=tmp_path / "ds",
        rig="quest2",
        sequences=1,
        frames_per_sequence=3,
        workers=1,
        body=kind,
        body_model=str(path),
        masks=True,
        progress=False,
    )
    render_dataset(cfg)
    ds = Dataset(tmp_path / "ds")
    seq = ds.sequence(ds.sequence_ids[0])
    assert ds.info(ds.sequence_ids[0])["body"]["model"] == kind
    assert seq["images"].shape == (3, 4, 120, 160) and (seq["masks"] > 0).any()  # the body is seen
