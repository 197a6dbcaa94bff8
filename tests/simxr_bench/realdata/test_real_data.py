"""Real-data evaluation: the dataset's source, SimXR's height protocol, ADT evaluation of aria-trained
methods, the Aria MPS reader, headset-only runs (``--headset-trajectory``) and their bad input.

Tiny data throughout: an aria render of 2 sequences x 24 frames, the ADT sample as shards, a
2-second copy of the MPS sample; runs of one DAgger epoch.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from simxr_bench.checkpoint import load_checkpoint, save_checkpoint
from simxr_bench.cli import main as bench_main
from simxr_bench.policies.registry import load_policy
from simxr_bench.policies.simxr.config import SimXRConfig
from simxr_bench.realdata.headset_stream import HeadsetStream
from simxr_bench.realdata.mps import (
    gravity_alignment,
    headset_trajectory,
    read_closed_loop_trajectory,
)
from simxr_bench.sensors import SensorStream
from simxr_bench.sim.humanoid import humanoid_for
from simxr_bench.sim.real_protocol import (
    MEAN_SKELETON,
    implied_head,
    standing_head_height,
    standing_pose,
)
from simxr_bench.train.distill import DistillConfig, DistillTrainer
from simxr_data.render import RenderConfig, render_dataset
from simxr_data.skeleton import JOINT_INDEX
from tests.cli_checks import one_line_error
from tests.conftest import SHARED
from tests.policy_checks import assert_never_reads_the_reference

ADT_SAMPLE = SHARED / "data" / "adt_sample"
MPS_SAMPLE = SHARED / "data" / "aria_mps_sample"
HEAD = JOINT_INDEX["Head"]
ONE_EPOCH = DistillConfig(
    epochs=1, num_envs=2, horizon=6, mini_epochs=1, minibatch=8, eval_every=0, checkpoint_every=1, workers=0
)
needs_adt = pytest.mark.skipif(not ADT_SAMPLE.is_dir(), reason="../shared/data/adt_sample not present")
needs_mps = pytest.mark.skipif(not MPS_SAMPLE.is_dir(), reason="../shared/data/aria_mps_sample not present")


# ------------------------------------------------------------------ shared data and runs
@pytest.fixture(scope="module")
def aria_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("real") / "aria"
    render_dataset(
        RenderConfig(out=out, rig="aria", sequences=2, frames_per_sequence=24, render_size=(160, 120), progress=False)
    )
    return out


@pytest.fixture(scope="module")
def adt_dir(tmp_path_factory) -> Path:
    if not ADT_SAMPLE.is_dir():
        pytest.skip("../shared/data/adt_sample not present")
    from simxr_data.adt.shards import AdtShardConfig, write_adt_shards

    out = tmp_path_factory.mktemp("real") / "adt"
    write_adt_shards(AdtShardConfig(ADT_SAMPLE, out, workers=1, progress=False))
    return out


def _train(aria_dir: Path, run: Path, vision: bool) -> Path:
    stream = SensorStream(aria_dir)
    cfg = SimXRConfig(backbone="small", mlp=(64, 64), views=2, image_size=stream.image_shape[1:], vision=vision)
    DistillTrainer(stream, cfg, ONE_EPOCH, run).train()
    return run


@pytest.fixture(scope="module")
def vision_run(tmp_path_factory, aria_dir) -> Path:
    return _train(aria_dir, tmp_path_factory.mktemp("real") / "vision", vision=True)


@pytest.fixture(scope="module")
def blind_run(tmp_path_factory, aria_dir) -> Path:
    return _train(aria_dir, tmp_path_factory.mktemp("real") / "blind", vision=False)


@pytest.fixture(scope="module")
def short_trajectory(tmp_path_factory) -> Path:
    """The first 2 s of the MPS sample (header and rows), in a folder as MPS writes it."""
    if not MPS_SAMPLE.is_dir():
        pytest.skip("../shared/data/aria_mps_sample not present")
    lines = (MPS_SAMPLE / "trajectory" / "closed_loop_trajectory.csv").read_text().splitlines()
    t0 = int(lines[1].split(",")[1])
    keep = [line for line in lines[1:] if int(line.split(",")[1]) - t0 <= 2_000_000]
    folder = tmp_path_factory.mktemp("real") / "mps" / "trajectory"
    folder.mkdir(parents=True)
    (folder / "closed_loop_trajectory.csv").write_text("\n".join([lines[0], *keep]) + "\n")
    return folder.parent


def _run(args: list[str]):
    res = CliRunner().invoke(bench_main, args)
    assert res.exit_code == 0, res.output
    return res


def _eval_adt(run: Path, adt_dir: Path, out: Path, *more: str):
    """``eval simxr`` of ``run`` on every ADT sequence, one environment, in this process."""
    args = ["--checkpoint", str(run), "--dataset", str(adt_dir), "--split", "all", "--envs", "1", "--workers", "0"]
    return _run(["eval", "simxr", *args, *more, "--out", str(out), "--quiet"])


# ------------------------------------------------------------------ source and protocol
def test_identity_names_the_source_and_protocol(aria_dir, adt_dir):
    render, adt = SensorStream(aria_dir), SensorStream(adt_dir)
    assert render.identity()["source"] == "render" and adt.identity()["source"] == "adt"
    assert render.identity()["protocol"] == adt.identity()["protocol"] == "synthetic"  # what training reads
    assert SensorStream(adt_dir, protocol="auto").protocol == "real"
    assert SensorStream(aria_dir, protocol="auto").protocol == "synthetic"
    # a method trained on the rendered aria rig sees ADT's images at its own size and orientation
    assert render.rig_name == adt.rig_name == "aria"
    assert render.image_shape == adt.image_shape == (2, 160, 120)


def test_standing_head_height_is_the_mean_bodys():
    pose = standing_pose()
    h = standing_head_height()
    assert h == pose.joints[HEAD, 2] and 1.45 < h < 1.56  # SimXR's code takes 1.5 m
    # the standing pose stands: the lowest collision geom just touches the floor
    from simxr_bench.sim.floor import lowest_geom_heights

    humanoid = humanoid_for(MEAN_SKELETON)
    qpos = humanoid.pose_to_qpos(pose.root_translation[None], np.eye(3)[None], _local_rotmats(pose.local_quats)[None])
    assert abs(float(lowest_geom_heights(humanoid.model, qpos).min())) < 2e-3


def _local_rotmats(quats: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(quats).as_matrix()


def test_height_protocol_lifts_frame_zero_and_keeps_relative_motion(aria_dir):
    synthetic, real = SensorStream(aria_dir), SensorStream(aria_dir, protocol="real")
    h = standing_head_height()
    for name in real.split("all"):
        a, b = synthetic.sensors(name), real.sensors(name)
        head0 = implied_head(b.headset_pose[0], b.T_head_headset)
        assert abs(head0[2, 3] - h) < 1e-3
        dz = b.height_shift
        assert dz != 0.0
        assert np.allclose(b.headset_pose[:, :3, :3], a.headset_pose[:, :3, :3], atol=0)
        assert np.allclose(b.headset_pose[:, :3, 3] - a.headset_pose[:, :3, 3], [0.0, 0.0, dz], atol=1e-12)
        assert np.allclose(b.joints - a.joints, [0.0, 0.0, dz], atol=1e-6)  # the scorer's truth, same frame
        assert np.allclose(b.headset_velocity, a.headset_velocity)
        # the reference: the mean body standing under the real headset
        ref = real.reference(name)
        assert np.allclose(ref.skeleton.offsets, MEAN_SKELETON.offsets)
        assert np.array_equal(ref.headset, b.headset_pose)
        head = implied_head(b.headset_pose, b.T_head_headset)
        assert np.abs(ref.body_pos[:, HEAD, :2] - head[:, :2, 3]).max() < 0.02
        assert np.allclose(ref.body_pos[:, HEAD, 2], h, atol=0.02)
        assert real.body_weight(name) == pytest.approx(humanoid_for(MEAN_SKELETON).weight)


def test_the_real_protocol_keeps_the_reference_from_the_method(aria_dir, vision_run):
    policy, _ = load_policy(vision_run, "simxr")
    assert_never_reads_the_reference(SensorStream(aria_dir, protocol="real"), policy)


# ------------------------------------------------------------------ ADT
@needs_adt
def test_adt_eval_of_an_aria_trained_run(tmp_path, adt_dir, vision_run):
    out = tmp_path / "adt.json"
    res = _eval_adt(vision_run, adt_dir, out)
    assert "protocol: real data" in res.output
    table = json.loads(out.read_text())
    src = table["source"]
    assert src["protocol"] == "real" and src["dataset"]["source"] == "adt"
    shift = src["real_protocol"]["height_shift_m"]
    assert len(shift) == 1 and all(np.isfinite(v) for v in shift.values())
    assert src["real_protocol"]["standing_head_height_m"] == pytest.approx(standing_head_height())
    assert {(r["label"], r["scoring"], r["joints"]) for r in table["rows"]} >= {
        ("all", "until fall", 11),
        ("all", "PHC", 11),
        ("successful", "until fall", 11),
        ("all", "until fall", 24),
    }
    for row in table["rows"]:
        if row["sequences"] == 0:
            continue
        for key in ("succ", "g_mpjpe", "mpjpe", "pa_mpjpe", "acc", "vel"):
            assert np.isfinite(row[key]), (row["label"], key)
    # the synthetic protocol on the same shards starts from the fitted body instead
    res = _eval_adt(vision_run, adt_dir, tmp_path / "syn.json", "--protocol", "synthetic")
    assert json.loads((tmp_path / "syn.json").read_text())["source"]["protocol"] == "synthetic"


@needs_adt
def test_adt_eval_refuses_other_rigs_and_image_sizes(tmp_path, adt_dir, vision_run):
    ckpt = load_checkpoint(vision_run)
    base = ["eval", "simxr", "--dataset", str(adt_dir), "--split", "all", "--workers", "0", "--quiet"]
    save_checkpoint(tmp_path / "quest", replace(ckpt, rig="quest2"))
    line = one_line_error([*base, "--checkpoint", str(tmp_path / "quest")])
    assert "'quest2' rig" in line and "'aria'" in line
    save_checkpoint(tmp_path / "big", replace(ckpt, config={**ckpt.config, "image_size": [320, 240]}))
    line = one_line_error([*base, "--checkpoint", str(tmp_path / "big")])
    assert "240x320" in line and "--output-size 240x320" in line


@needs_adt
def test_unrealego_evaluates_on_adt(tmp_path, aria_dir, adt_dir):
    from simxr_bench.policies.unrealego.config import UnrealEgoConfig
    from simxr_bench.policies.unrealego.data import load_frames
    from simxr_bench.train.unrealego import (
        UnrealEgoTrainConfig,
        UnrealEgoTrainer,
        choose_heatmap_joints,
    )

    stream = SensorStream(aria_dir)
    frames = load_frames(stream, stream.split("train"), 4)
    network = UnrealEgoConfig(
        views=2,
        image_size=stream.image_shape[1:],
        backbone="small",
        heatmap_joints=choose_heatmap_joints("seen", frames),
        decoder=(64, 64, 32, 32),
    )
    cfg = UnrealEgoTrainConfig(heatmap_epochs=1, pose_epochs=1, batch=8, frame_stride=4, checkpoint_every=1)
    UnrealEgoTrainer(stream, network, cfg, tmp_path / "ue", frames).train()
    out = tmp_path / "ue.json"
    _run(
        [
            "eval",
            "unrealego",
            "--checkpoint",
            str(tmp_path / "ue"),
            "--dataset",
            str(adt_dir),
            "--split",
            "all",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    table = json.loads(out.read_text())
    assert table["source"]["dataset"]["source"] == "adt"
    for row in table["rows"]:
        for key in ("mpjpe", "pa_mpjpe", "acc", "vel"):
            assert np.isfinite(row[key]), key


# ------------------------------------------------------------------ the MPS reader
@needs_mps
def test_mps_reader_projectaria_equals_own_parser_and_gives_30_fps():
    pytest.importorskip("projectaria_tools.core.mps", exc_type=ImportError)
    a = read_closed_loop_trajectory(MPS_SAMPLE, "projectaria_tools")
    b = read_closed_loop_trajectory(MPS_SAMPLE / "trajectory" / "closed_loop_trajectory.csv", "csv")
    assert a.reader == "projectaria_tools" and b.reader == "csv"
    assert len(a) == len(b) == 11517 and a.graph_uid == b.graph_uid
    assert np.array_equal(a.t_us, b.t_us)
    assert np.abs(a.T_world_device - b.T_world_device).max() < 1e-9
    assert np.array_equal(a.gravity_world, b.gravity_world)
    traj = headset_trajectory(MPS_SAMPLE, "aria")
    assert traj.fps == 30.0 and np.allclose(np.diff(traj.t_s), 1 / 30)
    # the recording lasts 12.3 s (its summary); its closed-loop poses span 11.4 s of it
    assert 11.3 < traj.duration_s <= 11.4 and traj.num_frames == 342
    own = headset_trajectory(MPS_SAMPLE, "aria", reader="csv")
    assert np.abs(own.T_world_headset - traj.T_world_headset).max() < 1e-9
    # z up: MPS's gravity is (0, 0, -9.81), and the worn headset's y axis (CPF: up) points up
    assert np.allclose(traj.gravity_world, [0.0, 0.0, -9.81])
    assert traj.T_world_headset[:, 2, 1].mean() > 0.95


def test_gravity_alignment_takes_any_gravity_to_minus_z():
    rng = np.random.default_rng(0)
    assert np.allclose(gravity_alignment(np.array([0.0, 0.0, -9.81])), np.eye(3))
    for g in [*rng.normal(size=(5, 3)), np.array([0.0, 0.0, 9.81])]:
        R = gravity_alignment(g)
        assert np.allclose(R @ (g / np.linalg.norm(g)), [0.0, 0.0, -1.0], atol=1e-9)
        assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)


@needs_mps
def test_headset_stream_applies_the_protocol(short_trajectory):
    traj = headset_trajectory(short_trajectory, "aria")
    from simxr_data.rig import load_rig

    mount = load_rig("aria").T_head_headset
    stream = HeadsetStream(traj.T_world_headset, mount, traj.fps)
    assert abs(implied_head(stream.headset_pose[0], mount)[2, 3] - standing_head_height()) < 1e-3
    rel = stream.headset_pose[:, :3, 3] - traj.T_world_headset[:, :3, 3]
    assert np.allclose(rel, rel[0]) and np.allclose(rel[:, :2], 0.0)
    assert np.array_equal(stream.reference("headset").headset, stream.headset_pose)


# ------------------------------------------------------------------ headset-only runs
@needs_mps
def test_headset_trajectory_end_to_end(tmp_path, short_trajectory, blind_run):
    out = tmp_path / "headset.json"
    res = _run(
        [
            "eval",
            "simxr",
            "--checkpoint",
            str(blind_run),
            "--headset-trajectory",
            str(short_trajectory),
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert "Succ:" in res.output and "zeroed" not in res.output
    result = json.loads(out.read_text())
    assert result["format"] == "simxr-headset-eval" and result["version"] == 1
    assert result["method"] == "simxr" and result["frames"] == 61 and result["images_zeroed"] is False
    assert result["succ"] in (0.0, 1.0) and result["success"] == (result["fall_frame"] is None)
    assert result["source"]["protocol"]["name"] == "real"
    assert result["source"]["trajectory"]["samples"] > 1900
    for row in result["rows"]:
        for key in ("head_error", "head_error_max", "acc", "vel"):
            assert np.isfinite(row[key]), key
    if result["success"]:
        assert result["rows"][0]["head_error_max"] <= 500.0
    try:
        import simxr_bench.video  # noqa: F401
    except ImportError:
        assert "not written" in result["video_note"]
    else:
        assert result["video"] and all(Path(p).is_file() and Path(p).stat().st_size > 0 for p in result["video"])
        assert all(Path(p).name.startswith("headset_avatar") for p in result["video"])


@needs_mps
def test_a_vision_method_runs_with_its_images_zeroed(short_trajectory, vision_run):
    from simxr_bench.realdata.headset_eval import evaluate_headset_trajectory

    traj = headset_trajectory(short_trajectory, "aria").trimmed(12)
    result = evaluate_headset_trajectory("simxr", vision_run, traj, progress=False)
    assert result.images_zeroed and result.frames == 12
    assert "zeroed as in the no-vision ablation" in result.to_markdown()


# ------------------------------------------------------------------ bad input
@needs_mps
def test_bad_inputs_are_one_line_errors(tmp_path, short_trajectory, blind_run, aria_dir):
    base = ["eval", "simxr", "--checkpoint", str(blind_run), "--quiet"]
    csv = (short_trajectory / "trajectory" / "closed_loop_trajectory.csv").read_text().splitlines()
    short = tmp_path / "short.csv"
    short.write_text("\n".join([*csv[:5], ",".join(csv[5].split(",")[:10]), *csv[6:20]]) + "\n")
    assert "line 6" in one_line_error([*base, "--headset-trajectory", str(short)])
    nan = tmp_path / "nan.csv"
    fields = csv[4].split(",")
    fields[5] = "nan"
    nan.write_text("\n".join([*csv[:4], ",".join(fields), *csv[5:20]]) + "\n")
    assert "NaN" in one_line_error([*base, "--headset-trajectory", str(nan)])
    text = tmp_path / "text.csv"
    text.write_text("not,a,trajectory\n1,2,3\n")
    assert "not an MPS closed-loop trajectory" in one_line_error([*base, "--headset-trajectory", str(text)])
    assert "not found" in one_line_error([*base, "--headset-trajectory", str(tmp_path / "missing.csv")])
    assert "no closed_loop_trajectory.csv" in one_line_error([*base, "--headset-trajectory", str(tmp_path)])
    both = one_line_error([*base, "--headset-trajectory", str(short_trajectory), "--dataset", str(aria_dir)])
    assert "exactly one of --dataset and --headset-trajectory" in both
    assert "exactly one" in one_line_error(base)
    assert "exactly one" in one_line_error(["eval", "kinpoly-v", "--checkpoint", str(blind_run), "--quiet"])
    line = one_line_error(
        ["eval", "unrealego", "--checkpoint", str(blind_run), "--headset-trajectory", str(short_trajectory), "--quiet"]
    )
    assert "images alone" in line


def test_own_parser_alone_reads_the_same_columns(tmp_path):
    """Without the MPS sample: a hand-written file through both readers."""
    header = (
        "graph_uid,tracking_timestamp_us,utc_timestamp_ns,tx_world_device,ty_world_device,tz_world_device,"
        "qx_world_device,qy_world_device,qz_world_device,qw_world_device,device_linear_velocity_x_device,"
        "device_linear_velocity_y_device,device_linear_velocity_z_device,angular_velocity_x_device,"
        "angular_velocity_y_device,angular_velocity_z_device,gravity_x_world,gravity_y_world,gravity_z_world,"
        "quality_score,geo_available,tx_ecef_device,ty_ecef_device,tz_ecef_device,qx_ecef_device,"
        "qy_ecef_device,qz_ecef_device,qw_ecef_device"
    )
    rows = [
        f"g,{1000 + 40000 * k},0,{0.01 * k},0.0,0.0,0.0,0.0,0.6,0.8,0,0,0,0,0,0,0.0,0.0,-9.81,1.0,0,0,0,0,0,0,0,1"
        for k in range(10)
    ]
    path = tmp_path / "closed_loop_trajectory.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    own = read_closed_loop_trajectory(tmp_path, "csv")
    assert len(own) == 10 and own.t_us[1] - own.t_us[0] == 40000
    assert np.allclose(own.T_world_device[:, 0, 3], 0.01 * np.arange(10))
    assert np.allclose(own.T_world_device[0, :3, :3], [[0.28, -0.96, 0.0], [0.96, 0.28, 0.0], [0.0, 0.0, 1.0]])
    try:
        import projectaria_tools.core.mps  # noqa: F401
    except ImportError:
        return
    theirs = read_closed_loop_trajectory(tmp_path, "projectaria_tools")
    assert np.array_equal(theirs.t_us, own.t_us) and np.allclose(theirs.T_world_device, own.T_world_device)
