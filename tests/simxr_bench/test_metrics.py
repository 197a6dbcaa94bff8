"""Pose metrics: definitions from NOTES.md checked on constructed cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from simxr_bench.metrics import ALL_JOINTS, aggregate, procrustes_align, sequence_errors
from simxr_data.skeleton import EVAL_JOINTS, JOINT_INDEX


def _walk(T: int = 40, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    base = rng.normal(scale=0.3, size=(1, 24, 3))
    t = np.arange(T)[:, None, None] / 30.0
    return base + np.concatenate([t * 1.2, np.zeros_like(t), 0.05 * np.sin(6 * t)], axis=-1)


def test_global_offset():
    gt = _walk()
    e = sequence_errors(gt + np.array([0.01, 0.0, 0.0]), gt)
    assert np.allclose(e.g_mpjpe, 10.0) and np.allclose(e.mpjpe, 0.0, atol=1e-9)
    assert np.allclose(e.pa_mpjpe, 0.0, atol=1e-6)
    assert np.allclose(e.vel, 0.0) and np.allclose(e.acc, 0.0)
    assert e.frames == gt.shape[0] - 1  # the reset frame is dropped


def test_device_relative_vs_root_relative():
    gt = _walk()
    pred = gt.copy()
    pred[:, JOINT_INDEX["Head"]] += np.array([0.02, 0.0, 0.0])  # only the head (the device) is off
    head_rel = sequence_errors(pred, gt, relative_to="head")
    root_rel = sequence_errors(pred, gt, relative_to="root")
    # device-relative: the other 10 evaluation joints are 20 mm off, the head itself 0
    assert np.allclose(head_rel.mpjpe, 20.0 * 10 / 11)
    assert np.allclose(root_rel.mpjpe, 20.0 / 11)
    assert np.allclose(root_rel.g_mpjpe, 20.0 / 11)


def test_procrustes_removes_similarity():
    gt = _walk()
    R = Rotation.from_euler("xyz", [0.3, -0.2, 1.0]).as_matrix()
    pred = 1.3 * gt @ R.T + np.array([0.5, -0.2, 0.1])
    assert np.allclose(procrustes_align(pred, gt), gt, atol=1e-9)
    e = sequence_errors(pred, gt)
    assert np.allclose(e.pa_mpjpe, 0.0, atol=1e-6) and e.g_mpjpe.mean() > 100
    # a reflection is not a rotation: it stays an error
    mirrored = gt * np.array([1.0, -1.0, 1.0])
    assert sequence_errors(mirrored, gt, ALL_JOINTS).pa_mpjpe.mean() > 1.0


def test_velocity_and_acceleration_errors():
    gt = _walk()
    pred = gt.copy()
    pred[10, list(EVAL_JOINTS)] += np.array([0.0, 0.0, 0.003])  # one frame 3 mm up
    e = sequence_errors(pred, gt)
    assert np.allclose(e.vel[[9, 10]], 3.0) and np.allclose(np.delete(e.vel, [9, 10]), 0.0)
    assert np.allclose(e.acc[[8, 10]], 3.0) and e.acc[9] == pytest.approx(6.0)
    assert e.acc.shape == (gt.shape[0] - 2,)


def test_aggregate_is_frame_weighted():
    a, b = _walk(11), _walk(41, seed=1)
    ea = sequence_errors(a + np.array([0.0, 0.01, 0.0]), a)  # 10 frames of 10 mm
    eb = sequence_errors(b + np.array([0.0, 0.0, 0.02]), b)  # 40 frames of 20 mm
    s = aggregate([ea, eb])
    assert s.sequences == 2 and s.frames == 50
    assert s["g_mpjpe"] == pytest.approx((10 * 10 + 40 * 20) / 50)


def test_bad_shapes():
    with pytest.raises(ValueError):
        sequence_errors(np.zeros((5, 24, 3)), np.zeros((6, 24, 3)))
    with pytest.raises(ValueError):
        sequence_errors(np.zeros((5, 24, 3)), np.zeros((5, 24, 3)), relative_to="pelvis")
