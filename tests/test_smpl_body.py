"""The optional SMPL body path (``--body smpl --body-model FILE``) through the real ``smplx``.

SMPL's model files cannot be shipped or downloaded here, so the test writes a
model file of SMPL's format (a pickled dict: v_template, shapedirs, posedirs,
J_regressor, weights, kintree_table, f) whose mesh is Anny's rest mesh moved to
SMPL's axes (Y up, facing +z, left at +x) and re-weighted to SMPL's 24 joints.
Everything downstream - smplx's loading and forward pass, the axis change, the
joint mapping, posing, rendering - is the real code.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import nnls

smplx = pytest.importorskip("smplx")

from simxr_data.body import load_body, pose_body  # noqa: E402
from simxr_data.body.smpl_body import R_OURS_SMPL, SMPL_ORDER  # noqa: E402
from simxr_data.builtin.generator import generate_clip  # noqa: E402
from simxr_data.skeleton import JOINT_INDEX, PARENTS  # noqa: E402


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


def write_smpl_like_model(path: Path, shapedirs=None) -> Path:
    """An SMPL-format model file of Anny's rest mesh; ``shapedirs(v_smpl, j_smpl)`` -> [V, 3, 10]
    gives it a shape space (default: none)."""
    anny = load_body("anny", None, None)
    ours_v, ours_j = anny.rest_vertices(), anny.skeleton.rest_positions()
    dense = anny.dense_weights()
    order = [JOINT_INDEX[n] for n in SMPL_ORDER]
    v_smpl = ours_v @ R_OURS_SMPL  # rows: ours = R smpl  ->  smpl = R^T ours
    j_smpl = ours_j[order] @ R_OURS_SMPL
    parents = [-1] + [order.index(PARENTS[order[i]]) for i in range(1, 24)]
    V = len(v_smpl)
    model = {
        "v_template": v_smpl, "f": anny.faces.astype(np.int64),
        "weights": dense[:, order], "J_regressor": np.stack([_regressor(v_smpl, j) for j in j_smpl]),
        "kintree_table": np.array([parents, list(range(24))], dtype=np.int64),
        "shapedirs": np.zeros((V, 3, 10)) if shapedirs is None else shapedirs(v_smpl, j_smpl),
        "posedirs": np.zeros((V, 3, 207)),
    }  # fmt: skip
    with open(path, "wb") as f:
        pickle.dump(model, f)
    return path


@pytest.fixture(scope="module")
def model_file(tmp_path_factory) -> Path:
    return write_smpl_like_model(tmp_path_factory.mktemp("smpl") / "SMPL_NEUTRAL.pkl")


def test_smpl_body_loads_in_our_axes(model_file):
    body = load_body("smpl", None, model_file)
    anny = load_body("anny", None, None)
    assert body.name == "smpl" and body.bind_vertices.shape == anny.bind_vertices.shape
    rest = body.skeleton.rest_positions()
    # Z up, facing +x, left at +y: the same skeleton as the mesh it came from (pelvis at the origin)
    expect = anny.skeleton.rest_positions()
    assert np.abs((rest - rest[0]) - (expect - expect[0])).max() < 1e-4
    assert rest[JOINT_INDEX["Head"], 2] > 0.4 and rest[JOINT_INDEX["L_Shoulder"], 1] > 0.1


def test_smpl_body_poses_with_its_own_skeleton(model_file):
    body = load_body("smpl", None, model_file)
    posed = pose_body(body, generate_clip("walk", seed=0, duration=1.0))
    assert np.isfinite(posed.vertices).all()
    fk, _ = posed.clip.skeleton.forward_kinematics(posed.clip.root_translation, posed.clip.local_quats)
    assert np.abs(fk - posed.joints).max() < 1e-6  # labels = the skeleton the mesh is posed with
    # standing on the floor: the lowest vertex within 3 cm of z = 0
    assert np.abs(posed.vertices[..., 2].min(axis=1)).max() < 0.03


def test_render_with_smpl_body(model_file, tmp_path):
    from simxr_data.dataset import Dataset
    from simxr_data.render import RenderConfig, render_dataset

    cfg = RenderConfig(out=tmp_path / "ds", rig="quest2", sequences=1, frames_per_sequence=3, workers=1,
                       body="smpl", body_model=str(model_file), masks=True, progress=False)  # fmt: skip
    render_dataset(cfg)
    ds = Dataset(tmp_path / "ds")
    seq = ds.sequence(ds.sequence_ids[0])
    assert ds.info(ds.sequence_ids[0])["body"]["model"] == "smpl"
    assert seq["images"].shape == (3, 4, 120, 160) and (seq["masks"] > 0).any()  # the body is seen
