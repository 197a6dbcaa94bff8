"""Optional SMPL betas in the ADT fit: a known shape is recovered from ADT-format joints."""

from __future__ import annotations

import pickle
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("smplx")

from simxr_data.adt.betas import load_shape_space
from simxr_data.adt.fit import FitConfig
from simxr_data.adt.fit_library import fit_adt
from simxr_data.adt.writer import write_adt_folder
from simxr_data.builtin.generator import generate_clip
from simxr_data.library import MotionLibrary
from tests.simxr_data.body.test_smpl_body import write_smpl_like_model

from .test_adt_fit import T_HEAD_DEVICE

TRUE_BETAS = np.array([0.8, -1.2, 1.0, 0, 0, 0, 0, 0, 0, 0])


def _shape_space(v: np.ndarray, j: np.ndarray) -> np.ndarray:
    """SMPL axes (Y up, left at +x): beta0 scales the body about the pelvis by 5 %, beta1
    lengthens the legs by 4 %, beta2 the arms by 5 % (per unit)."""
    pelvis, hip_y, shoulder_x = j[0], j[1, 1], j[16, 0]
    dirs = np.zeros((len(v), 3, 10))
    dirs[:, :, 0] = 0.05 * (v - pelvis)
    dirs[:, 1, 1] = -0.04 * np.clip(hip_y - v[:, 1], 0.0, None)
    dirs[:, 0, 2] = 0.05 * np.sign(v[:, 0]) * np.clip(np.abs(v[:, 0]) - shoulder_x, 0.0, None)
    return dirs


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    return write_smpl_like_model(tmp_path_factory.mktemp("smpl") / "SMPL_NEUTRAL.pkl", _shape_space)


def test_shape_space_is_smpls_joint_regression(model_file):
    """Rest joints at any betas equal J_regressor (v_template + shapedirs beta), in our axes."""
    from simxr_data.body.smpl_body import R_OURS_SMPL, SMPL_ORDER
    from simxr_data.skeleton import JOINT_INDEX

    with open(model_file, "rb") as f:
        m = pickle.load(f)
    space = load_shape_space(str(model_file))
    expect = (m["J_regressor"] @ (m["v_template"] + m["shapedirs"] @ TRUE_BETAS)) @ R_OURS_SMPL.T
    got = space.joints(TRUE_BETAS)[[JOINT_INDEX[n] for n in SMPL_ORDER]]
    assert np.abs(got - expect).max() < 1e-5  # smplx keeps float32


def test_known_betas_are_recovered(model_file, tmp_path):
    space = load_shape_space(str(model_file))
    clip = replace(generate_clip("walk", seed=2, duration=3.0), skeleton=space.skeleton(TRUE_BETAS))
    folder = write_adt_folder(tmp_path / "seq", clip, T_HEAD_DEVICE, noise_m=0.01, seed=5)
    fit_adt(folder, tmp_path / "lib", workers=1, cfg=FitConfig(smpl_model=str(model_file)))
    ((_, fitted),) = list(MotionLibrary(tmp_path / "lib").clips())
    betas = np.asarray(fitted.metadata["betas"])
    assert fitted.metadata["body_model"] == "smpl"
    assert np.abs(betas - TRUE_BETAS).max() < 0.25, betas.round(2)
    # the clip's skeleton is SMPL's at the fitted betas, and the joints follow the motion
    assert np.abs(fitted.skeleton.offsets - space.skeleton(betas).offsets).max() < 1e-6  # betas stored to 1e-5
    n = min(fitted.num_frames, clip.num_frames)
    err = np.linalg.norm(fitted.joint_positions()[:n] - clip.joint_positions()[:n], axis=-1).mean()
    assert err < 0.015
