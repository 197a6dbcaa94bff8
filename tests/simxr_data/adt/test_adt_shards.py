"""ADT as dataset shards: the real sample through adt-shards, the reader, verify; bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from mcap.reader import make_reader

from simxr_data.adt.shards import AdtShardConfig, write_adt_shards
from simxr_data.adt.vrs import open_slam_recording
from simxr_data.cli import main as cli
from simxr_data.dataset import Dataset
from simxr_data.shards.verify import verify_dataset
from tests.conftest import SHARED

ADT_SAMPLE = SHARED / "data" / "adt_sample"
pytestmark = pytest.mark.skipif(not ADT_SAMPLE.is_dir(), reason="../shared/data/adt_sample not present")
ADT_FILES = ("metadata.json", "aria_trajectory.csv", "skeleton_aria_association.json", "Skeleton_T.json")


@pytest.fixture(scope="module")
def adt_dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("adt") / "ds"
    result = CliRunner().invoke(cli, ["adt-shards", str(ADT_SAMPLE), "--rig", "aria", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


def _copy_sample(dest: Path, vrs: bool = True) -> Path:
    dest.mkdir(parents=True)
    for name in ADT_FILES:
        shutil.copy(ADT_SAMPLE / name, dest / name)
    if vrs:
        (dest / "video.vrs").symlink_to(ADT_SAMPLE / "video.vrs")
    return dest


def test_real_sample_reads_back(adt_dataset):
    ds = Dataset(adt_dataset)
    assert ds.cameras == ("camera-slam-left", "camera-slam-right")
    (seq_id,) = ds.sequence_ids
    seq = ds.sequence(seq_id)
    T = len(seq["images"])
    assert T == 3  # the sample's three SLAM captures, all within a skeleton interval of the skeleton
    # upright (portrait) monochrome images at a quarter of the sensor, real content
    assert seq["images"].shape == (T, 2, 160, 120) and seq["images"].dtype == np.uint8
    assert seq["images"].std() > 20
    for key in ("headset_pose", "camera_poses", "joints", "local_quats", "root_translation"):
        assert np.isfinite(seq[key]).all(), key
    # the sample's depth renders cover 2 of its 3 frames: this sequence is labelled in-frame only
    assert (seq["visible"] == seq["in_frame"]).all() and "masks" not in seq
    assert seq["in_frame"].any(axis=(0, 2)).all()  # each camera sees some fitted joint (the arms)
    info = ds.info(seq_id)
    assert info["source"] == "adt" and info["visibility"] == "in_frame"
    assert info["fit_error_mm"]["mean"] < 30.0
    assert info["image_quarter_turns"] == {"camera-slam-left": 1, "camera-slam-right": 1}
    # the worn device sits on the fitted head: within 25 cm of it, nearly rigidly over the clip
    assert np.linalg.norm(np.asarray(info["T_head_headset_measured"])[:3, 3]) < 0.25
    assert info["mount_spread"]["m"] < 0.02
    # the torch path
    item = ds.torch_dataset()[0]
    assert tuple(item["images"].shape) == (T, 2, 1, 160, 120)


def test_headset_pose_is_the_device_pose_through_the_cpf(adt_dataset):
    from simxr_data.adt.reader import read_sequence

    ds = Dataset(adt_dataset)
    seq_id = ds.sequence_ids[0]
    info = ds.info(seq_id)
    rec = open_slam_recording(ADT_SAMPLE)
    adt = read_sequence(ADT_SAMPLE)
    t = np.asarray(info["device_time_ns"])
    # the sample's trajectory rows are at the capture times (to the microsecond)
    k = [int(np.argmin(np.abs(adt.device_t_ns - ti))) for ti in t]
    expect = adt.T_world_device[k] @ rec.T_device_cpf
    got = ds.sequence(seq_id)["headset_pose"]
    assert np.abs(got - expect).max() < 1e-3


def test_labels_follow_the_real_calibration(adt_dataset):
    """uv = the VRS camera's projection of the joint, turned upright and scaled by 1/4."""
    from simxr_data.cameras.rotate import turn_pixels

    ds = Dataset(adt_dataset)
    seq_id = ds.sequence_ids[0]
    frame = ds.frame(seq_id, 1)
    rec = open_slam_recording(ADT_SAMPLE)
    for v, cam in enumerate(rec.rig.cameras):
        T_wc = frame.headset_pose @ cam.T_headset_camera
        p = (frame.joints - T_wc[:3, 3]) @ T_wc[:3, :3]
        uv = turn_pixels(cam.camera.project(p), cam.camera.size, 1)
        uv_out = 0.25 * (uv + 0.5) - 0.5
        sel = frame.in_frame[v]
        assert sel.any()
        assert np.abs(uv_out[sel] - frame.uv[v][sel]).max() < 1e-3


def test_shards_verify_and_open_with_plain_mcap(adt_dataset):
    report = verify_dataset(adt_dataset)
    assert report.ok, report.problems
    shard = next(adt_dataset.glob("shard-*.mcap"))
    with open(shard, "rb") as f:
        topics = {ch.topic for ch in make_reader(f).get_summary().channels.values()}
    assert {"/camera-slam-left/image", "/camera-slam-right/calibration", "/headset/pose", "/tf"} <= topics


def test_deterministic_and_resumable(adt_dataset, tmp_path):
    out = tmp_path / "again"
    cfg = AdtShardConfig(ADT_SAMPLE, out, workers=1, progress=False)
    first = write_adt_shards(cfg)
    assert first.shards_written == 1
    shard = out / "shard-00000.mcap"
    assert shard.read_bytes() == (adt_dataset / "shard-00000.mcap").read_bytes()
    again = write_adt_shards(cfg)
    assert again.shards_written == 0 and again.shards_kept == 1


def test_folder_of_sequences_skips_bad_ones_and_splits_by_sequence(tmp_path):
    root = tmp_path / "adt"
    for name in ("seq_a", "seq_b", "seq_c", "seq_d", "seq_e"):
        _copy_sample(root / name)
    _copy_sample(root / "seq_novrs", vrs=False)
    report = write_adt_shards(AdtShardConfig(root, tmp_path / "ds", workers=2, progress=False))
    assert report.shards_written == 5 and len(report.skipped) == 1
    assert report.skipped[0].startswith("seq_novrs: no video.vrs")
    ds = Dataset(tmp_path / "ds")
    splits = {ds.rows[s]["motion_id"]: ds.rows[s]["split"] for s in ds.sequence_ids}
    assert sorted(splits.values()).count("test") == 1  # round(0.2 * 6 folders) by ADT sequence


@pytest.mark.parametrize(
    "case, message",
    [
        ("no_vrs", "no video.vrs"),
        ("broken_vrs", "video.vrs"),
        ("not_adt", "not an ADT sequence"),
        ("no_overlap", "do not overlap"),
        ("quest_rig", "is not an Aria SLAM camera"),
        ("odd_size", "not a uniform scale"),
    ],
)
def test_bad_input(tmp_path, case, message):
    folder, args = tmp_path / "seq", []
    if case == "not_adt":
        folder.mkdir()
        (folder / "notes.txt").write_text("hello")
    else:
        _copy_sample(folder, vrs=case not in ("no_vrs", "broken_vrs"))
    if case == "broken_vrs":
        (folder / "video.vrs").write_bytes(b"not a vrs file" * 100)
    if case == "no_overlap":
        csv = (folder / "aria_trajectory.csv").read_text().splitlines()
        shifted = [csv[0]] + [
            ",".join([r.split(",")[0], str(int(r.split(",")[1]) + 10**9)] + r.split(",")[2:]) for r in csv[1:]
        ]
        (folder / "aria_trajectory.csv").write_text("\n".join(shifted) + "\n")
    if case == "quest_rig":
        args = ["--rig", "quest2"]
    if case == "odd_size":
        args = ["--output-size", "160x120"]
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["adt-shards", str(folder), "--out", str(out), *args])
    assert result.exit_code == 2, result.output
    line = result.output.strip().splitlines()[-1]
    assert line.startswith("error: ") and message in line, line
    assert not list(out.glob("shard-*.mcap")) and not (out / "index.parquet").exists()


def test_depth_tested_visibility_and_masks_where_adt_rendered_depth(tmp_path):
    """Frames 0-1 of the sample have ADT's depth renders (with and without the body): the
    body mask and depth-tested visibility come from them."""
    out = tmp_path / "ds"
    write_adt_shards(AdtShardConfig(ADT_SAMPLE, out, min_frames=2, max_frames=2, workers=1, progress=False))
    ds = Dataset(out)
    first = ds.sequence_ids[0]
    assert ds.info(first)["visibility"] == "depth"
    seq = ds.sequence(first)
    assert seq["masks"].shape == seq["images"].shape
    body = seq["masks"] > 0
    assert 0.02 < body.mean() < 0.3  # the arms
    vis, inf = seq["visible"], seq["in_frame"]
    assert (vis <= inf).all() and vis.any() and (inf & ~vis).any()
    # a visible joint lies on the body mask
    t, v, j = np.nonzero(vis)
    u = np.rint(seq["uv"][t, v, j]).astype(int)
    assert body[t, v, u[:, 1], u[:, 0]].all()
    assert ds.info(ds.sequence_ids[1])["visibility"] == "in_frame"  # frame 2 has no depth render


def test_depth_stream_mapping_is_consistent():
    """345-2 / 345-3 are the left / right SLAM cameras' z-depth: the scene seen by the left camera,
    moved into the right one, has the right camera's depth (median within 1 cm)."""
    from simxr_data.adt.vrs import open_depth_recording

    rec, depth = open_slam_recording(ADT_SAMPLE), open_depth_recording(ADT_SAMPLE)
    left, right = rec.rig.cameras
    z_left, _ = depth.at(left.label, int(rec.t_ns[0]))
    z_right, _ = depth.at(right.label, int(rec.t_ns[0]))
    u, v = np.meshgrid(np.arange(0, 640, 8), np.arange(0, 480, 8))
    uv = np.stack([u.ravel(), v.ravel()], 1).astype(float)
    rays = left.camera.unproject(uv)
    z = z_left[v.ravel(), u.ravel()]
    ok = left.camera.pixel_valid(uv) & (z > 0)
    p_left = rays[ok] * (z[ok] / rays[ok, 2])[:, None]
    T = np.linalg.inv(right.T_headset_camera) @ left.T_headset_camera
    p_right = p_left @ T[:3, :3].T + T[:3, 3]
    seen = right.camera.valid(p_right)
    px = np.rint(right.camera.project(p_right[seen])).astype(int)
    inside = (px[:, 0] >= 0) & (px[:, 0] < 640) & (px[:, 1] >= 0) & (px[:, 1] < 480)
    err = np.abs(z_right[px[inside, 1], px[inside, 0]] - p_right[seen][inside, 2])
    assert inside.sum() > 500 and np.median(err) < 0.01
