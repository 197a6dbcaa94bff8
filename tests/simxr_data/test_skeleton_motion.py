"""Skeleton FK (numpy and torch), MotionClip derived quantities, resampling, splitting, npz."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
import roma
import torch
from scipy.spatial.transform import Rotation

from simxr_data.motion import MotionClip
from simxr_data.skeleton import (
    DEFAULT_SKELETON,
    EVAL_JOINT_NAMES,
    JOINT_NAMES,
    LEFT_RIGHT_PAIRS,
    MIRROR_PERMUTATION,
    PARENTS,
)
from simxr_data.skeleton import JOINT_INDEX as J


def _random_clip(n: int = 40, fps: float = 30.0, seed: int = 0) -> MotionClip:
    rng = np.random.default_rng(seed)
    rotvec = 0.3 * rng.standard_normal((n, 24, 3)).cumsum(axis=0) / np.sqrt(np.arange(1, n + 1))[:, None, None]
    quats = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_quat().reshape(n, 24, 4)
    trans = np.cumsum(0.01 * rng.standard_normal((n, 3)), axis=0) + [0, 0, 0.9]
    return MotionClip(fps=fps, root_translation=trans, local_quats=quats, metadata={"activity": "test"})


def test_topology():
    assert len(JOINT_NAMES) == 24 and PARENTS[0] == -1
    assert all(PARENTS[j] < j for j in range(1, 24))  # parents first
    assert len(EVAL_JOINT_NAMES) == 11
    for left, right in LEFT_RIGHT_PAIRS:
        assert JOINT_NAMES[left][2:] == JOINT_NAMES[right][2:]
        assert MIRROR_PERMUTATION[left] == right and MIRROR_PERMUTATION[right] == left
    # Rest pose: upright, facing +x, left side towards +y.
    rest = DEFAULT_SKELETON.rest_positions()
    assert rest[J["Head"], 2] > 0.5 and rest[J["L_Ankle"], 2] < -0.8
    assert rest[J["L_Hip"], 1] > 0 > rest[J["R_Hip"], 1]
    assert rest[J["L_Toe"], 0] > rest[J["L_Ankle"], 0]
    assert 0.9 < DEFAULT_SKELETON.standing_pelvis_height() < 1.0


def test_fk_against_hand_chain():
    clip = _random_clip()
    pos, _ = clip.global_transforms()
    t = 7
    # Walk the chain root -> L_Wrist by hand with scipy rotations.
    chain = [J[n] for n in ("Pelvis", "Torso", "Spine", "Chest", "L_Thorax", "L_Shoulder", "L_Elbow", "L_Wrist")]
    r = Rotation.identity()
    p = clip.root_translation[t]
    for parent, child in itertools.pairwise(chain):
        r = r * Rotation.from_quat(clip.local_quats[t, parent])
        p = p + r.apply(DEFAULT_SKELETON.offsets[child])
    np.testing.assert_allclose(pos[t, J["L_Wrist"]], p, atol=1e-12)


def test_fk_torch_matches_numpy_and_is_differentiable():
    clip = _random_clip(n=5)
    pos, rot = clip.global_transforms()
    quats = torch.tensor(clip.local_quats, requires_grad=True)
    trans = torch.tensor(clip.root_translation)
    tpos, trot = DEFAULT_SKELETON.forward_kinematics_quat_torch(trans, quats)
    np.testing.assert_allclose(tpos.detach().numpy(), pos, atol=1e-10)
    np.testing.assert_allclose(trot.detach().numpy(), rot, atol=1e-10)
    tpos[:, J["R_Hand"]].sum().backward()
    assert torch.isfinite(quats.grad).all() and quats.grad.abs().sum() > 0
    # 6D parametrisation through roma, as the fitting code uses it.
    sixd = roma.rotmat_to_unitquat(trot)  # round trip through roma conventions
    assert torch.allclose(roma.unitquat_to_rotmat(sixd), trot, atol=1e-10)


def test_velocities():
    n, fps = 60, 30.0
    t = np.arange(n) / fps
    trans = np.column_stack([1.5 * t, np.zeros(n), np.full(n, 0.9)])
    spin = Rotation.from_euler("z", 0.8 * t[:, None]).as_quat()  # 0.8 rad/s about z
    quats = np.tile(Rotation.identity().as_quat(), (n, 24, 1))
    quats[:, 0] = spin
    clip = MotionClip(fps=fps, root_translation=trans, local_quats=quats)
    np.testing.assert_allclose(clip.linear_velocities()[:, 0], [[1.5, 0, 0]] * n, atol=1e-9)
    np.testing.assert_allclose(clip.angular_velocities()[:, 5], [[0, 0, 0.8]] * n, atol=1e-9)


def test_resample_120_to_30_keeps_every_fourth_frame():
    clip = _random_clip(n=121, fps=120.0)
    low = clip.resample(30.0)
    assert low.fps == 30.0 and low.num_frames == 31
    np.testing.assert_allclose(low.root_translation, clip.root_translation[::4], atol=1e-12)
    dots = np.abs(np.sum(low.local_quats * clip.local_quats[::4], axis=-1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-9)
    # In between, slerp: the midpoint of two keyframes has half the relative angle.
    mid = clip.resample(240.0)
    r0, r1, rm = (
        Rotation.from_quat(q[J["L_Knee"]]) for q in (clip.local_quats[3], clip.local_quats[4], mid.local_quats[7])
    )
    assert (r0.inv() * rm).magnitude() == pytest.approx((r0.inv() * r1).magnitude() / 2, abs=1e-9)


def test_split_sequences():
    clip = _random_clip(n=1000)
    seqs = clip.split_sequences(450, 30)
    assert [s.num_frames for s in seqs] == [333, 334, 333]
    assert sum(s.num_frames for s in seqs) == 1000
    np.testing.assert_array_equal(seqs[1].root_translation, clip.root_translation[333:667])
    assert seqs[1].metadata["frame_offset"] == 333
    assert seqs[1].metadata["time_offset_s"] == pytest.approx(333 / clip.fps)


def test_frame_offset_is_in_frames_of_the_clip_rate():
    """A lead-in trimmed at 120 fps, then resampled to 30 fps and split: frame_offset counts
    30 fps frames of the source, time_offset_s seconds."""
    clip = replace(_random_clip(n=1200), fps=120.0).slice(40, 1200)  # 40 source frames = 1/3 s
    assert clip.metadata["frame_offset"] == 40
    low = clip.resample(30.0)
    assert low.metadata["frame_offset"] == 10 and low.metadata["time_offset_s"] == pytest.approx(1 / 3)
    second = low.split_sequences(150, 30)[1]
    assert second.metadata["frame_offset"] == 10 + low.split_sequences(150, 30)[0].num_frames
    assert second.metadata["time_offset_s"] == pytest.approx(second.metadata["frame_offset"] / 30.0)
    assert _random_clip(n=20).split_sequences(450, 30) == []
    assert [s.num_frames for s in _random_clip(n=450).split_sequences()] == [450]


def test_npz_round_trip_is_exact(tmp_path):
    clip = _random_clip()
    path = tmp_path / "clip.npz"
    clip.save(path)
    back = MotionClip.load(path)
    np.testing.assert_array_equal(back.root_translation, clip.root_translation)
    np.testing.assert_array_equal(back.local_quats, clip.local_quats)
    np.testing.assert_array_equal(back.skeleton.offsets, clip.skeleton.offsets)
    assert back.fps == clip.fps and back.metadata == clip.metadata
    assert back.to_npz_bytes() == clip.to_npz_bytes()  # same bytes: deterministic files


def test_clip_rejects_bad_data():
    clip = _random_clip(n=3)
    bad = clip.root_translation.copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        MotionClip(fps=30, root_translation=bad, local_quats=clip.local_quats)
    with pytest.raises(ValueError, match="at least one frame"):
        MotionClip(fps=30, root_translation=np.zeros((0, 3)), local_quats=np.zeros((0, 24, 4)))
