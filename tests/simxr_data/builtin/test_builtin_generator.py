"""The built-in generator: every activity, three seeds, kinematically clean."""

from __future__ import annotations

import numpy as np
import pytest

from simxr_data.builtin.generator import ACTIVITY_NAMES, generate_clip
from simxr_data.quality import check_clip
from simxr_data.skeleton import JOINT_INDEX as J

PAPER_SET = {
    "walk",
    "jog",
    "turn",
    "sidestep",
    "walk_backward",
    "reach",
    "wave",
    "point",
    "box",
    "arm_raise",
    "stretch",
    "kick",
    "squat",
    "lunge",
    "knee_raise",
    "mixture",
}


def test_all_activities_offered():
    assert PAPER_SET <= set(ACTIVITY_NAMES)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("activity", ACTIVITY_NAMES)
def test_activity_is_clean(activity, seed):
    clip = generate_clip(activity, seed=seed, duration=10.0)
    assert clip.fps == 30.0 and clip.num_frames >= 300
    report = check_clip(clip)
    assert report.lowest_sole >= -0.005, "a foot goes below the floor"
    assert report.max_stance_slide < 0.02, "a stance foot slides"
    assert report.range_excess_deg <= 0.0, f"{report.worst_joint} outside its range"
    assert report.hinge_violation_deg <= 10.0, "a knee or elbow bends the wrong way"
    assert report.max_acceleration <= 80.0, "acceleration spike"
    assert report.max_jump < 0.5
    pos, rot = clip.global_transforms()
    soles = clip.skeleton.sole_positions(pos, rot)[..., 2]
    assert (soles.min(axis=1) < 0.01).all() or activity == "jog", "no foot on the ground"
    assert 1.4 <= np.percentile(pos[:, J["Head"], 2], 90) <= 2.0


def test_seeds_vary_and_repeat():
    a, b, a2 = (generate_clip("walk", seed=s, duration=6.0) for s in (0, 1, 0))
    np.testing.assert_array_equal(a.local_quats, a2.local_quats)
    speed = [np.linalg.norm(c.root_translation[-1, :2] - c.root_translation[0, :2]) for c in (a, b)]
    assert abs(speed[0] - speed[1]) > 0.05  # different speed or heading


def test_locomotion_moves_as_named():
    fwd = generate_clip("walk", seed=3, duration=8.0)
    back = generate_clip("walk_backward", seed=3, duration=8.0)
    side = generate_clip("sidestep", seed=3, duration=8.0)
    for clip, expect in ((fwd, 1.0), (back, -1.0)):
        _, rot = clip.global_transforms()
        heading = rot[:, J["Pelvis"], :2, 0]  # body x axis in the floor plane
        velocity = np.gradient(clip.root_translation[:, :2], axis=0)
        along = np.sum(heading * velocity, axis=1).sum()
        assert np.sign(along) == expect and abs(along) > 1.5
    _, rot = side.global_transforms()
    lateral = np.sum(rot[:, J["Pelvis"], :2, 1] * np.gradient(side.root_translation[:, :2], axis=0), axis=1).sum()
    assert abs(lateral) > 1.0
