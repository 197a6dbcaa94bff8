"""Shards: real MCAP files readable by the plain reader with their protobuf schemas; index, verify,
random access, determinism and resuming after a kill."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from simxr_data import Dataset
from simxr_data.cli import main
from simxr_data.errors import InputError
from simxr_data.render import RenderConfig, render_dataset
from simxr_data.shards.project_messages import PROJECT_TOPICS
from simxr_data.shards.verify import verify_dataset
from simxr_data.shards.writer import sha256_file

ARGS = {
    "sequences": 3,
    "frames_per_sequence": 20,
    "sequences_per_shard": 1,
    "masks": True,
    "depth": True,
    "render_size": (160, 120),
    "progress": False,
}
CLI_ARGS = [
    "--sequences",
    "3",
    "--frames-per-sequence",
    "20",
    "--sequences-per-shard",
    "1",
    "--masks",
    "--depth",
    "--render-size",
    "160x120",
    "--quiet",
]
CAMERAS = ("cam0", "cam1", "cam2", "cam3")


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("render") / "ds"
    report = render_dataset(RenderConfig(out=out, **ARGS))
    assert report.shards_written == 3 and report.frames_rendered == 60
    return out


def _shard_hashes(folder: Path) -> dict[str, str]:
    return {p.name: sha256_file(p) for p in sorted(folder.glob("shard-*.mcap"))}


def test_shards_decode_with_plain_mcap_and_foxglove_schemas(dataset_dir):
    for shard in sorted(dataset_dir.glob("shard-*.mcap")):
        counts: dict[str, int] = {}
        with open(shard, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            assert summary.chunk_indexes and summary.statistics.message_count > 0
            for schema, channel, _ in reader.iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                assert channel.message_encoding == "protobuf" and schema.encoding == "protobuf"
                assert schema.name.startswith("simxr." if channel.topic in PROJECT_TOPICS else "foxglove.")
            f.seek(0)
            for _, channel, _, decoded in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/cam1/image", "/cam1/calibration", "/headset/pose", "/tf", "/body/joints", "/cam1/depth"]
                + list(PROJECT_TOPICS)
            ):
                if channel.topic == "/cam1/image":
                    img = cv2.imdecode(np.frombuffer(decoded.data, np.uint8), cv2.IMREAD_UNCHANGED)
                    assert decoded.format == "png" and img.shape == (120, 160) and img.dtype == np.uint8
                elif channel.topic == "/cam1/calibration":
                    assert decoded.distortion_model == "kannala_brandt" and decoded.width == 160
                elif channel.topic == "/headset/pose":
                    assert decoded.frame_id == "world"
                elif channel.topic == "/tf":
                    assert len(decoded.transforms) == 1 + len(CAMERAS)
                elif channel.topic == "/body/joints":
                    assert len(decoded.poses) == 24
                elif channel.topic == "/cam1/depth":
                    assert decoded.encoding == "16UC1" and decoded.width == 160
                elif channel.topic == "/body/state":
                    assert len(decoded.local_quats_xyzw) == 24 and len(decoded.joint_positions) == 24
                elif channel.topic == "/visibility":
                    assert [c.camera for c in decoded.cameras] == list(CAMERAS)
                    assert all(len(c.uv) == len(c.visible_depth) == 24 for c in decoded.cameras)
                elif channel.topic == "/sequence":
                    assert decoded.frames == 20 and [c.label for c in decoded.cameras] == list(CAMERAS)
                else:
                    assert decoded.frame == decoded.drawn_for  # /randomization, frame mode
        for cam in CAMERAS:
            for kind in ("image", "calibration", "joints", "mask", "depth"):
                assert counts[f"/{cam}/{kind}"] == 20
        for topic in ("/headset/pose", "/tf", "/body/joints", "/body/state", "/visibility", "/randomization"):
            assert counts[topic] == 20
        assert counts["/sequence"] == 1


def test_index_and_dataset_json(dataset_dir):
    rows = pq.read_table(dataset_dir / "index.parquet").to_pylist()
    assert [r["shard"] for r in rows] == ["shard-00000.mcap", "shard-00001.mcap", "shard-00002.mcap"]
    for r in rows:
        assert r["frames"] == 20 and r["frame_start"] == 0 and r["rig"] == "quest2" and r["seed"] == 0
        assert r["split"] in ("train", "test") and r["motion_id"].startswith("builtin_")
        assert r["shard_sha256"] == sha256_file(dataset_dir / r["shard"])
    meta = json.loads((dataset_dir / "dataset.json").read_text())
    assert meta["complete"] and meta["format_version"] == 1 and meta["rig"]["name"] == "quest2"
    assert meta["output_size"] == [160, 120] and meta["render_size"] == [160, 120]
    assert "anny" in meta["packages"] and "command" in meta and meta["frames"] == 60


def test_verify_passes_then_names_damaged_and_unindexed_shards(dataset_dir, tmp_path):
    assert verify_dataset(dataset_dir).ok
    bad = tmp_path / "bad"
    shutil.copytree(dataset_dir, bad)
    shard = bad / "shard-00001.mcap"
    shard.write_bytes(shard.read_bytes()[: shard.stat().st_size // 2])  # truncated
    shutil.copy(bad / "shard-00000.mcap", bad / "shard-00007.mcap")  # not in the index
    report = verify_dataset(bad)
    assert report.bad_shards == ["shard-00001.mcap", "shard-00007.mcap"]
    result = CliRunner().invoke(main, ["verify", str(bad)])
    assert result.exit_code == 1 and "BAD shard-00001.mcap" in result.output
    flipped = tmp_path / "flipped"
    shutil.copytree(dataset_dir, flipped)
    data = bytearray((flipped / "shard-00002.mcap").read_bytes())
    data[len(data) // 3] ^= 0xFF
    (flipped / "shard-00002.mcap").write_bytes(bytes(data))
    assert verify_dataset(flipped).bad_shards == ["shard-00002.mcap"]


def test_random_access_and_torch(dataset_dir):
    ds = Dataset(dataset_dir)
    seq = ds.sequence_ids[1]
    whole = ds.sequence(seq)
    f = ds.frame(seq, 7)
    assert np.array_equal(f.images, whole["images"][7]) and np.allclose(f.joints, whole["joints"][7])
    assert whole["images"].shape == (20, 4, 120, 160) and whole["masks"].shape == (20, 4, 120, 160)
    assert not (whole["visible"] & ~whole["in_frame"]).any()
    assert np.allclose(
        whole["camera_poses"][:, 1],
        whole["headset_pose"] @ np.asarray(ds.info(seq)["cameras"]["cam1"]["T_headset_camera"]),
    )
    with pytest.raises(IndexError):
        ds.frame(seq, 20)
    # per-frame randomisation: background, lights and clothing change on every frame
    draws = [ds.frame(seq, t).randomization for t in range(4)]
    for key in ("background", "lighting", "outfit"):
        assert len({json.dumps(d[key], sort_keys=True) for d in draws}) == 4, key
    loader = ds.dataloader(batch_size=2, num_workers=2)
    batches = list(loader)
    assert sum(len(b["sequence"]) for b in batches) == 3
    b = batches[0]
    assert b["images"].shape == (2, 20, 4, 1, 120, 160) and str(b["images"].dtype) == "torch.uint8"
    assert b["visible"].shape == (2, 20, 4, 24) and b["headset_pose"].shape == (2, 20, 4, 4)


def test_same_arguments_give_identical_bytes_with_any_worker_count(dataset_dir, tmp_path):
    render_dataset(RenderConfig(out=tmp_path / "again", workers=2, **ARGS))
    assert _shard_hashes(tmp_path / "again") == _shard_hashes(dataset_dir)


def test_resume_after_killing_a_worker_mid_shard(dataset_dir, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-c", "from simxr_data.cli import main; main()", "render", "--out", str(out)] + CLI_ARGS
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            if (out / "shard-00000.mcap").exists() and list(out.glob(".shard-00001.mcap.*.tmp")):
                break
            time.sleep(0.02)
        else:
            pytest.fail("the run never reached the middle of the second shard")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert not (out / "shard-00001.mcap").exists() and not (out / "index.parquet").exists()
    assert not json.loads((out / "dataset.json").read_text())["complete"]
    kept = (out / "shard-00000.mcap").stat().st_mtime_ns
    report = render_dataset(RenderConfig(out=out, **ARGS))
    assert report.shards_kept == 1 and report.shards_written == 2
    assert (out / "shard-00000.mcap").stat().st_mtime_ns == kept
    assert not list(out.glob(".*.tmp")) and verify_dataset(out).ok
    assert _shard_hashes(out) == _shard_hashes(dataset_dir)
    assert render_dataset(RenderConfig(out=out, **ARGS)).shards_kept == 3  # nothing left to do


def test_other_arguments_or_foreign_folders_are_refused(dataset_dir, tmp_path):
    with pytest.raises(InputError) as err:
        render_dataset(RenderConfig(out=dataset_dir, **{**ARGS, "seed": 1}))
    assert "other arguments" in str(err.value) and "\n" not in str(err.value)
    (tmp_path / "x.txt").write_text("not a dataset")
    with pytest.raises(InputError):
        render_dataset(RenderConfig(out=tmp_path, **ARGS))
    with pytest.raises(InputError):
        render_dataset(RenderConfig(out=tmp_path / "y", **{**ARGS, "render_size": (100, 100)}))


def test_cli_render_verify_preview(tmp_path):
    out = tmp_path / "cli"
    r = CliRunner().invoke(
        main,
        [
            "render",
            "--out",
            str(out),
            "--rig",
            "aria",
            "--sequences",
            "1",
            "--frames-per-sequence",
            "3",
            "--render-size",
            "160x120",
            "--quiet",
            "--randomize",
            "sequence",
        ],
    )
    assert r.exit_code == 0, r.output
    assert CliRunner().invoke(main, ["verify", str(out)]).exit_code == 0
    r = CliRunner().invoke(main, ["preview", str(out), "--video", str(tmp_path / "v.mp4")])
    assert r.exit_code == 0, r.output
    sheet = cv2.imread(str(out / "preview.png"))
    assert sheet is not None and sheet.shape[1] == 2 * 160 * 2
    assert (tmp_path / "v.mp4").stat().st_size > 1000
    ds = Dataset(out)  # --randomize sequence: one draw for the whole sequence
    draws = [ds.frame(ds.sequence_ids[0], t).randomization for t in range(3)]
    assert [d.pop("frame") for d in draws] == [0, 1, 2]
    assert all(d == draws[0] for d in draws)
    bad = CliRunner().invoke(main, ["render", "--out", str(tmp_path / "z"), "--rig", "nope.yaml"])
    assert bad.exit_code == 2 and "error: " in bad.output and "nope.yaml" in bad.output


def test_render_from_a_motion_library(tmp_path):
    from simxr_data.importers.import_motions import BuiltinSpec, import_motions
    from simxr_data.library import MotionLibrary

    lib = tmp_path / "motions"
    import_motions("builtin", lib, builtin=BuiltinSpec(("wave", "squat"), 1, 0, 2.0), progress=False)
    rows = {r["id"]: r for r in MotionLibrary(lib).rows()}
    out = tmp_path / "ds"
    render_dataset(
        RenderConfig(
            out=out,
            motions=str(lib),
            frames_per_sequence=4,
            render_size=(160, 120),
            randomize_shape=True,
            progress=False,
        )
    )
    ds = Dataset(out)
    assert sorted(ds.sequence_ids) == sorted(rows)
    for seq in ds.sequence_ids:
        assert ds.rows[seq]["split"] == rows[seq]["split"] and ds.frames(seq) == 4
    shapes = {ds.rows[s]["body_shape"] for s in ds.sequence_ids}
    assert len(shapes) == 2  # --randomize-shape: one shape per sequence, recorded
    offsets = [np.asarray(ds.info(s)["skeleton_offsets"]) for s in ds.sequence_ids]
    assert np.abs(offsets[0] - offsets[1]).max() > 0.002


def test_pose_and_annotation_messages_carry_their_inputs():
    from scipy.spatial.transform import Rotation

    from simxr_data.shards.messages import annotations_message, pose_messages

    rng = np.random.default_rng(0)

    def transform(seed: int) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = Rotation.random(random_state=seed).as_matrix(), rng.normal(size=3)
        return T

    def matrix(translation, rotation) -> np.ndarray:  # 4x4 of a Foxglove position and orientation
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat([rotation.x, rotation.y, rotation.z, rotation.w]).as_matrix()
        T[:3, 3] = [translation.x, translation.y, translation.z]
        return T

    T_wh, T_hc = transform(0), {"cam0": transform(1), "cam1": transform(2)}
    rotations, positions = Rotation.random(24, random_state=3).as_matrix(), rng.normal(size=(24, 3))
    head, tf, joints = pose_messages(12 * 10**9 + 345, T_wh, T_hc, positions, rotations)
    for msg in (head, *tf.transforms, joints):
        assert (msg.timestamp.seconds, msg.timestamp.nanos) == (12, 345)
    assert head.frame_id == "world" and np.allclose(matrix(head.pose.position, head.pose.orientation), T_wh, atol=1e-12)
    assert [(t.parent_frame_id, t.child_frame_id) for t in tf.transforms] == [
        ("world", "headset"),
        ("headset", "cam0"),
        ("headset", "cam1"),
    ]
    for t, T in zip(tf.transforms, [T_wh, *T_hc.values()]):
        assert np.allclose(matrix(t.translation, t.rotation), T, atol=1e-12)
    assert joints.frame_id == "world" and len(joints.poses) == 24
    for p, x, R in zip(joints.poses, positions, rotations):
        assert [p.position.x, p.position.y, p.position.z] == x.tolist() and p.orientation.w >= 0
        assert np.allclose(matrix(p.position, p.orientation)[:3, :3], R, atol=1e-12)

    uv = rng.uniform(0, 160, size=(24, 2))
    in_frame = np.arange(24) % 3 != 0
    visible = in_frame & (np.arange(24) % 2 == 0)
    green, orange = annotations_message(5, uv, in_frame, visible).points
    assert [(p.x, p.y) for p in green.points] == [tuple(x) for x in uv[visible].tolist()]
    assert [(p.x, p.y) for p in orange.points] == [tuple(x) for x in uv[in_frame & ~visible].tolist()]
    assert green.fill_color.g > 0.5 and orange.fill_color.r == 1.0 and green.thickness == 3.0
    assert len(annotations_message(5, uv, in_frame, in_frame).points) == 1  # nothing occluded: green only
    none = np.zeros(24, bool)
    assert len(annotations_message(5, uv, none, none).points) == 0  # nothing in frame: no groups
