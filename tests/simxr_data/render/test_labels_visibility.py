"""Joint visibility from the body-segment rendering (render/labels.py): a joint is visible where
one of its own adjacent segments is drawn at its pixel; dataset.json's per-joint shares."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from simxr_data import Dataset
from simxr_data.body import anny_body, pose_body
from simxr_data.builtin.generator import generate_clip
from simxr_data.cli import main
from simxr_data.randomize import DomainRandomizer, body_surface
from simxr_data.render import RenderConfig, frame_inputs, render_dataset
from simxr_data.render.backend import PyrenderBackend
from simxr_data.render.frame_renderer import FrameRenderer, head_poses, headset_mount
from simxr_data.render.labels import (
    ADJACENT_SEGMENTS,
    CameraLabels,
    JointProjection,
    adjacent_drawn,
    joint_labels,
    segment_window_radius,
)
from simxr_data.rig import load_rig
from simxr_data.shards.index import read_index
from simxr_data.skeleton import JOINT_INDEX, JOINT_NAMES

J = JOINT_INDEX


def _names(joint: str) -> list[str]:
    return [JOINT_NAMES[s] for s in ADJACENT_SEGMENTS[J[joint]]]


def test_adjacent_segments_are_the_segments_meeting_at_the_joint():
    assert _names("L_Knee") == ["L_Hip", "L_Knee"]  # thigh and shin
    assert _names("R_Ankle") == ["R_Knee", "R_Ankle"]  # shin and foot
    assert _names("L_Wrist") == ["L_Elbow", "L_Wrist"]  # forearm and hand
    assert _names("L_Toe") == ["L_Ankle", "L_Toe"]
    assert _names("Pelvis") == ["Pelvis", "L_Hip", "R_Hip", "Torso"]  # the root: what hangs from it
    assert _names("R_Shoulder") == ["Chest", "R_Thorax", "R_Shoulder"]  # past the thin collar
    assert "Head" not in _names("Neck")


def test_adjacent_drawn_looks_within_the_radius():
    half, radius = segment_window_radius(4.0)  # 640x480 renders for 160x120 images: 1 output px
    assert (half, radius) == (4, 4.0)
    windows = np.full((24, 2 * half + 1, 2 * half + 1), J["Spine"], np.int16)  # the torso everywhere
    windows[J["L_Knee"], half, half + 4] = J["L_Knee"]  # the shin 4 px off: within 1 output px
    windows[J["L_Ankle"], half + 3, half + 3] = J["L_Knee"]  # 4.2 px off, in the window's corner: too far
    windows[J["L_Wrist"]] = -1  # nothing drawn
    seen = adjacent_drawn(windows, radius)
    assert seen[J["L_Knee"]] and not seen[J["L_Ankle"]] and not seen[J["L_Wrist"]]
    assert seen[J["Spine"]] and seen[J["Chest"]] and not seen[J["Head"]]


def test_labels_without_a_segment_rendering_keep_the_depth_flag():
    """Labels of real recordings (ADT: a depth render, no segments) keep the depth test as
    ``visible``; labels made without a depth flag copy ``visible`` into ``visible_depth``."""
    proj = JointProjection(
        np.tile([0.0, 0.0, 1.0], (24, 1)), np.full((24, 2), 5.0), np.full((24, 2), 10.0), np.arange(24) % 2 == 0
    )
    surface = np.where(np.arange(24) % 4 == 0, 1.0, 0.5)  # every other in-frame joint behind a surface
    lab = joint_labels(proj, surface, np.ones((12, 16), bool), np.full(24, 0.1))
    assert np.array_equal(lab.visible, lab.visible_depth) and np.array_equal(lab.visible, np.arange(24) % 4 == 0)
    adjacent = np.ones(24, bool)
    lab = joint_labels(proj, surface, np.ones((12, 16), bool), np.full(24, 0.1), adjacent)
    assert np.array_equal(lab.visible, proj.in_frame) and np.array_equal(lab.visible_depth, np.arange(24) % 4 == 0)
    copied = CameraLabels(proj.uv, proj.in_frame, proj.in_frame.copy(), np.ones(24))
    assert np.array_equal(copied.visible_depth, proj.in_frame) and copied.visible_depth is not copied.visible


def test_segments_are_drawn_per_triangle_and_read_in_windows():
    """Two squares of segments 3 and 7 and a nearer triangle whose vertices lie in two segments:
    each pixel reads the nearest triangle's segment, a triangle's being its last (provoking)
    vertex's; nothing drawn and outside the tile read -1; the colour is drawn as ever."""
    z, zt = 0.5, 0.4
    verts = np.array(
        [[-0.2, -0.1, z], [0, -0.1, z], [0, 0.1, z], [-0.2, 0.1, z], [0, -0.1, z], [0.2, -0.1, z], [0.2, 0.1, z]]
        + [[0, 0.1, z], [-0.05, -0.05, zt], [0.05, -0.05, zt], [0, 0.05, zt]],
        np.float32,
    )
    faces = np.array([[0, 2, 1], [0, 3, 2], [4, 6, 5], [4, 7, 6], [8, 10, 9]])
    segments = np.array([3, 3, 3, 3, 7, 7, 7, 7, 12, 20, 15])  # the triangle (8, 10, 9): 12, 15, 20
    backend = PyrenderBackend(faces, len(verts), (64, 64), segments=segments)
    try:
        backend.set_body(verts, np.full(len(verts), 0.5, np.float32))
        colour = np.zeros((64, 64, 2), np.uint8)
        for _ in range(2):  # the first draw uploads the mesh; the second overwrites it in place
            backend.render_into(np.eye(4), (100.0, 100.0, 31.5, 31.5), colour)
            w = backend.read_segments(np.array([10, 31, 55, 63]), np.array([31, 31, 31, 63]), 2)
            assert w.shape == (4, 5, 5) and w.dtype == np.int16
            assert (w[0] == 3).all() and w[1, 2, 2] == 20 and (w[2] == 7).all()
            assert (w[3] == -1).all()  # a corner of the tile: nothing drawn, and partly outside it
            assert colour[31, 10, 1] == 255 and colour[31, 10, 0] == 128  # albedo 0.5 under unit ambient
        with pytest.raises(ValueError, match="segments"):
            PyrenderBackend(faces, len(verts), (64, 64), segments=segments + 240)
    finally:
        backend.close()


@pytest.fixture(scope="module")
def walk_frame():
    """Frame 21 of the built-in walk (seed 0), quest2 at 320x240 -> 160x120, with range
    images: the left leg swings forward, the left hand hangs behind the belly in cam2."""
    body = anny_body()
    rig = load_rig("quest2")
    posed = pose_body(body, generate_clip("walk", seed=0, duration=2.0, fps=30))
    T_heads = head_poses(posed) @ headset_mount(rig, body)
    fr = FrameRenderer(rig, body, (320, 240), (160, 120))
    segments: dict[int, np.ndarray] = {}
    draw_tiles = fr._draw_tiles

    def keep_segments(i, T, pixels, with_range):  # the segment windows the labels were made from
        out = draw_tiles(i, T, pixels, with_range)
        segments[i] = out[2]
        return out

    fr._draw_tiles = keep_segments
    rz = DomainRandomizer(0)
    t = 21
    try:
        draw = rz.draw("walk", t)
        cams = fr.camera_poses(T_heads[t])
        inputs = frame_inputs.resolve_frame(
            posed, t, body_surface(body, draw.outfit), draw, rz, T_heads[t], cams, "walk"
        )
        out = fr.render(inputs.scene, posed.joints[t], body, with_range=True)
    finally:
        fr.close()
    return out, {c.label: segments[i] for i, c in enumerate(fr.rig.cameras)}


def test_knee_and_ankle_under_their_own_skin_are_visible(walk_frame):
    """Seen from the headset the knee lies under the thigh's and shin's skin and the ankle under
    the shin's: visible, though the depth test counts their own limbs as occluders."""
    out, segments = walk_frame
    lab = out["cam2"].labels
    half = segments["cam2"].shape[1] // 2
    for joint in ("L_Knee", "L_Ankle"):
        j = J[joint]
        assert lab.in_frame[j] and lab.visible[j] and not lab.visible_depth[j], joint
        assert segments["cam2"][j, half, half] in ADJACENT_SEGMENTS[j]  # its own limb at its very pixel
        rng = out["cam2"].range[round(lab.uv[j, 1]), round(lab.uv[j, 0])]
        assert 0 < rng < lab.range[j]  # that skin lies in front of the joint


def test_joints_behind_other_parts_are_occluded(walk_frame):
    """The left wrist behind the belly and the pelvis and hips under it are in frame but
    occluded: the torso is drawn at their pixels, well in front of them."""
    out, segments = walk_frame
    lab, seg = out["cam2"].labels, segments["cam2"]
    half = seg.shape[1] // 2
    torso = {J["Torso"], J["Spine"], J["Chest"]}
    for joint in ("L_Wrist", "Pelvis", "L_Hip", "R_Hip"):
        j = J[joint]
        assert lab.in_frame[j] and not lab.visible[j], joint
        assert int(seg[j, half, half]) in torso - set(ADJACENT_SEGMENTS[j]), joint
        rng = out["cam2"].range[round(lab.uv[j, 1]), round(lab.uv[j, 0])]
        assert 0 < rng < lab.range[j] - 0.1, joint


def test_joints_out_of_frame_are_not_visible(walk_frame):
    out, _ = walk_frame
    for cf in out.values():
        lab = cf.labels
        assert not (lab.visible & ~lab.in_frame).any() and not (lab.visible_depth & ~lab.in_frame).any()
        assert not lab.in_frame[J["Head"]] and not lab.visible[J["Head"]]  # the cameras sit on the head
    assert sum(int((~cf.labels.in_frame).sum()) for cf in out.values()) > 24


# ------------------------------------------------------------------ dataset.json shares
def _shares_from_shards(out) -> dict:
    """Per-joint in-frame / visible shares recomputed from the shards' /visibility messages."""
    ds = Dataset(out)
    in_frame = np.concatenate([ds.sequence(s)["in_frame"] for s in ds.sequence_ids])  # [T, V, 24]
    visible = np.concatenate([ds.sequence(s)["visible"] for s in ds.sequence_ids])
    cams = {c: {"in_frame": in_frame[:, v].mean(0), "visible": visible[:, v].mean(0)} for v, c in enumerate(ds.cameras)}
    rig = {"in_frame": in_frame.any(1).mean(0), "visible": visible.any(1).mean(0)}
    return {"frames": len(in_frame), "cameras": cams, "rig": rig}


def _assert_same_shares(stored: dict, expected: dict) -> None:
    assert stored["frames"] == expected["frames"] and stored["joints"] == list(JOINT_NAMES)
    for group, got in [("rig", stored["rig"])] + [(c, stored["cameras"][c]) for c in expected["cameras"]]:
        want = expected["rig"] if group == "rig" else expected["cameras"][group]
        for flag in ("in_frame", "visible"):
            assert np.allclose(got[flag], want[flag], atol=1e-6), (group, flag)
        assert np.all(np.asarray(got["visible_depth"]) <= np.asarray(got["in_frame"]) + 1e-9)


def test_dataset_json_shares_are_the_shards_and_survive_a_resume(tmp_path):
    cfg = RenderConfig(
        out=tmp_path / "ds",
        sequences=3,
        frames_per_sequence=4,
        sequences_per_shard=2,
        render_size=(160, 120),
        progress=False,
    )
    render_dataset(cfg)
    meta_path = cfg.out / "dataset.json"
    shares = json.loads(meta_path.read_text())["joint_visibility"]
    _assert_same_shares(shares, _shares_from_shards(cfg.out))
    assert shares["frames"] == 12 and max(shares["rig"]["visible"]) > 0
    assert all("visibility" not in row for row in read_index(cfg.out))  # the counts live in the shards

    # a run killed after its first shard: no index, dataset.json incomplete; the re-run keeps the
    # finished shard, counted from its own metadata, and renders the other
    (cfg.out / "shard-00001.mcap").unlink()
    (cfg.out / "index.parquet").unlink()
    meta = json.loads(meta_path.read_text())
    meta.pop("joint_visibility")
    meta_path.write_text(json.dumps({**meta, "complete": False}))
    report = render_dataset(cfg)
    assert (report.shards_kept, report.shards_written) == (1, 1)
    assert json.loads(meta_path.read_text())["joint_visibility"] == shares

    result = CliRunner().invoke(main, ["info", str(cfg.out)])
    assert result.exit_code == 0, result.output
    row = next(line.split() for line in result.output.splitlines() if line.split()[:1] == ["L_Knee"])
    rig = shares["rig"]
    k = J["L_Knee"]
    assert row[1:4] == [f"{100 * rig[f][k]:.1f}" for f in ("in_frame", "visible", "visible_depth")]
    assert "rendered dataset" in result.output and len(row) == 4 + 2 * len(shares["cameras"])
