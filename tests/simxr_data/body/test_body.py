"""The body: Anny retargeted to SMPL-24; labels are the skeleton the mesh is posed with."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.optimize import nnls

from simxr_data.body import Skinner, anny_body, load_body, pose_body, sample_phenotypes
from simxr_data.body.anny_body import JOINT_BONES, R_OURS_ANNY, anny_model
from simxr_data.body.skinning import rest_vertices
from simxr_data.builtin.generator import generate_clip
from simxr_data.errors import InputError
from simxr_data.randomness import rng_for
from simxr_data.skeleton import JOINT_INDEX, JOINT_NAMES, PARENTS, PHC_MEAN_OFFSETS


@pytest.fixture(scope="module")
def body():
    return anny_body()


@pytest.fixture(scope="module")
def posed(body):
    return pose_body(body, generate_clip("mixture", seed=3, duration=4.0))


def anny_forward(body, posed, frames):
    """Pose Anny through its own forward pass: world bone poses from our retarget, then
    Anny's local-bone parameters of them, then Anny's FK and skinning from those."""
    model = anny_model()
    groups = body.extras["bone_groups"]
    ph = body.extras["phenotype_kwargs"]
    with torch.no_grad():
        P = model(None, phenotype_kwargs=ph)["rest_bone_poses"][0].numpy()
    origin = R_OURS_ANNY @ body.extras["origin_anny"]
    G, p = posed.rotations[frames], posed.joints[frames]
    W = np.zeros((len(frames), len(groups), 4, 4))
    W[..., 3, 3] = 1.0
    for b, j in enumerate(groups):
        GC = G[:, j] @ body.canonical_rotations[j]
        W[:, b, :3, :3] = R_OURS_ANNY.T @ GC @ (R_OURS_ANNY @ P[b, :3, :3])
        head = R_OURS_ANNY @ P[b, :3, 3] - origin
        W[:, b, :3, 3] = (np.einsum("tab,b->ta", GC, head - body.bind_joints[j]) + p[:, j]) @ R_OURS_ANNY
    with torch.no_grad():
        world = model(torch.from_numpy(W), phenotype_kwargs=ph, pose_parameterization="world")
        local = model.get_pose_parameterization(world, "local-bone")
        out = model(local, phenotype_kwargs=ph, pose_parameterization="local-bone")
    heads = out["bone_poses"][..., :3, 3].numpy() @ R_OURS_ANNY.T
    labels = list(model.bone_labels)
    joints = np.stack([heads[:, [labels.index(x) for x in JOINT_BONES[n]]].mean(1) for n in JOINT_NAMES], 1)
    return joints, out["vertices"].numpy() @ R_OURS_ANNY.T


def test_anny_joints_are_the_label_joints(body, posed):
    """Anny's own FK (from its local-bone parameters) puts every joint on the label skeleton."""
    frames = np.arange(0, posed.num_frames, 15)
    joints, _ = anny_forward(body, posed, frames)
    err = np.linalg.norm(joints - posed.joints[frames], axis=-1)
    assert err.max() < 1e-3  # 1 mm (measured ~1e-14 m)


def test_fast_skinning_equals_annys(body, posed):
    frames = np.arange(0, posed.num_frames, 15)
    _, vertices = anny_forward(body, posed, frames)
    assert np.abs(vertices - posed.vertices[frames]).max() < 1e-4  # 0.1 mm (float32)


def test_mesh_regressed_joints_agree_within_1cm(body):
    """Joints regressed from the posed mesh (a fixed convex combination of the skin ring
    around each joint, exact at rest) stay within 1 cm of the label joints."""
    W = body.dense_weights()
    rest_v, rest_j = rest_vertices(body), body.skeleton.rest_positions()
    names = ["L_Hip", "L_Knee", "L_Ankle", "R_Hip", "R_Knee", "R_Ankle", "Spine", "Neck", "L_Wrist", "R_Wrist"]
    regressors = {}
    for name in names:
        j = JOINT_INDEX[name]
        ring = np.flatnonzero((W[:, j] > 0.25) & (W[:, PARENTS[j]] > 0.25))
        A = np.vstack([rest_v[ring].T, np.ones(len(ring))])
        w, residual = nnls(A, np.append(rest_j[j], 1.0))
        assert residual < 1e-4, name
        regressors[j] = (ring, w)
    for activity in ("walk", "mixture"):
        p = pose_body(body, generate_clip(activity, seed=1, duration=4.0))
        for j, (ring, w) in regressors.items():
            mesh_joint = np.einsum("v,tvk->tk", w, p.vertices[:, ring])
            err = np.linalg.norm(mesh_joint - p.joints[:, j], axis=1)
            assert err.max() < 0.01, f"{JOINT_NAMES[j]} {activity}: {err.max() * 1000:.1f} mm"


def test_rest_pose_is_a_t_pose_looking_ahead(body):
    rest = body.skeleton.rest_positions()
    for side, s in (("L", 1), ("R", -1)):
        sh, wr = rest[JOINT_INDEX[f"{side}_Shoulder"]], rest[JOINT_INDEX[f"{side}_Wrist"]]
        arm = (wr - sh) / np.linalg.norm(wr - sh)
        assert s * arm[1] > 0.99  # arm out to the side, horizontal
        hip, ankle = rest[JOINT_INDEX[f"{side}_Hip"]], rest[JOINT_INDEX[f"{side}_Ankle"]]
        leg = (ankle - hip) / np.linalg.norm(ankle - hip)
        assert leg[2] < -0.99
    # limb directions are PHC's, limb lengths are Anny's
    for name in ("L_Elbow", "L_Wrist", "L_Knee", "R_Ankle"):
        j = JOINT_INDEX[name]
        a, b = body.skeleton.offsets[j], PHC_MEAN_OFFSETS[j]
        assert np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b) > 0.9999
    assert 0.07 < body.eyes_in_head[0] < 0.12 and abs(body.eyes_in_head[1]) < 1e-6
    assert 1.70 < body.surface.height.max() < 1.80  # the fixed default body is 1.75 m


def test_feet_stay_on_the_floor(body):
    """Retargeting scales the root so a clip standing on the floor stands on it with Anny."""
    p = pose_body(body, generate_clip("walk", seed=2, duration=3.0))
    lowest = p.vertices[..., 2].min(axis=1)
    assert np.abs(lowest).max() < 0.03
    assert p.clip.skeleton is body.skeleton


def test_batched_skinning_matches_single_frames(body, posed):
    sk = Skinner(body)
    one = sk.skin(posed.rotations[5:6], posed.joints[5:6])
    np.testing.assert_allclose(one[0], posed.vertices[5], atol=1e-6)


def test_randomized_shape_changes_the_skeleton_and_keeps_agreement(body):
    shape = sample_phenotypes(rng_for(0, "body-shape", "seq"))
    other = load_body("anny", shape)
    assert other.shape == {**other.shape, **{k: round(v, 6) for k, v in shape.items()}}
    assert np.abs(other.skeleton.offsets - body.skeleton.offsets).max() > 0.005
    p = pose_body(other, generate_clip("walk", seed=1, duration=2.0))
    joints, _ = anny_forward(other, p, np.array([0, 30]))
    assert np.linalg.norm(joints - p.joints[[0, 30]], axis=-1).max() < 1e-3


def test_smpl_needs_model_files():
    with pytest.raises((InputError, ValueError)) as err:
        load_body("smpl", None, None)
    assert "\n" not in str(err.value)
