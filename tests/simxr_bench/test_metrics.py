"""Pose metrics: definitions from NOTES.md checked on constructed cases; the table of metrics."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from simxr_bench.cli import main as bench_main
from simxr_bench.eval.method import MethodRow, evaluate_method
from simxr_bench.metrics import (
    ALL_JOINTS,
    METRICS,
    Metric,
    aggregate,
    frame_metrics,
    procrustes_align,
    register,
    registered,
    sequence_errors,
    table_metrics,
)
from simxr_bench.policies.simxr.config import SimXRConfig
from simxr_bench.policies.simxr.model import SimXRNet
from simxr_bench.policies.simxr.policy import SimXRPolicy
from simxr_bench.sensors import SensorStream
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


def _max_error(pred: np.ndarray, gt: np.ndarray, joints: list[int], anchor: int) -> np.ndarray:
    """A metric the toolkit does not have: the worst joint's distance per frame (mm)."""
    return np.linalg.norm(pred[:, joints] - gt[:, joints], axis=-1).max(axis=-1) * 1000.0


MAX_ERROR = Metric("max_error", "max error", "mm", _max_error)


def test_a_registered_metric_reaches_the_eval_file_the_console_and_table2(tmp_path, quest_dir):
    """One entry in the table of metrics, registered by this test only: the evaluation code
    computes it, the eval file and the console table hold it, the report's Table 2 shows it."""
    stream = SensorStream(quest_dir)
    names = stream.split("all")
    torch.manual_seed(0)
    config = SimXRConfig(backbone="small", mlp=(32, 32), vision=False, views=4, image_size=stream.image_shape[1:])
    with registered(MAX_ERROR):
        table = evaluate_method(stream, SimXRPolicy(SimXRNet(config)), names, envs=3, workers=0, progress=False)
        table.source = {
            "checkpoint": str(tmp_path / "run" / "checkpoint.pt"),
            "split": "all",
            "dataset": stream.identity(),
        }
        table.model = {"size_mb": 0.1, "physics": True, "config": config.to_dict(), "train_config": {}}
        (tmp_path / "run").mkdir()
        table.save(tmp_path / "run" / "test.json")
        console = table.to_markdown()
        res = CliRunner().invoke(
            bench_main, ["report", str(tmp_path / "run"), "--out", str(tmp_path / "r"), "--no-video"]
        )
        assert res.exit_code == 0, res.output
    assert "max_error" not in METRICS  # registered for the block only

    saved = json.loads((tmp_path / "run" / "test.json").read_text())
    row = saved["rows"][0]
    assert list(row)[-1] == "max_error" and row["max_error"] > row["g_mpjpe"] > 0  # the worst joint above the mean
    pieces = [e["errors"]["max_error"] for e in saved["episodes"]]  # per-sequence sums for the bootstrap
    assert row["max_error"] == pytest.approx(sum(p[0] for p in pieces) / sum(p[1] for p in pieces))
    assert "| max error |" in console and f"| {row['max_error']:.1f} |" in console
    with open(tmp_path / "r" / "table2.csv") as f:
        rows = list(csv.DictReader(f))
    measured = next(r for r in rows if r["source"] == "measured")
    assert float(measured["max error"]) == pytest.approx(row["max_error"])
    assert float(measured["max error low"]) <= row["max_error"] <= float(measured["max error high"])
    assert all(r["max error"] == "" for r in rows if r["source"] == "paper")  # the paper has no such figure
    md = (tmp_path / "r" / "report.md").read_text()
    table2 = md[md.index("## Table 2") : md.index("## Table 3")]
    assert "| max error |" in table2 and f"{row['max_error']:.1f} [" in table2


def test_the_table_of_metrics():
    assert [m.column for m in table_metrics()] == ["Succ (%)", "G-MPJPE", "MPJPE", "PA-MPJPE", "acc", "vel"]
    assert [m.key for m in frame_metrics()] == ["g_mpjpe", "mpjpe", "pa_mpjpe", "vel", "acc"]  # the files' order
    with pytest.raises(ValueError, match="registered already"):
        register(Metric("vel", "vel", "mm/frame", _max_error))
    with pytest.raises(ValueError, match="per-frame function"):
        register(Metric("other", "other", "%", None))
    with registered(Metric("far", "far", "mm", _max_error, needs_physics=True)):
        row = MethodRow("all", "until fall", 11, 1, 10, succ=1.0, g_mpjpe=5.0, mpjpe=4.0, far=9.0)
        assert row.far == 9.0 and row.without_physics().values == {
            "succ": None,
            "g_mpjpe": None,
            "mpjpe": 4.0,
            "far": None,
        }
