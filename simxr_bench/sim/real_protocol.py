"""SimXR's real-data protocol: one mean body, the headset at its standing height, a
standing reference under the headset.

Real recordings (ADT, a headset's own tracking) have no body the simulator could
start from or be reset to, and SimXR trains and evaluates one fixed body shape
(the paper's supplement, "Body Shape Used for Evaluation"). So, as SimXR's
real-data processing does:

* **body**: the mean body (:data:`MEAN_SKELETON`, PHC's mean-shape SMPL offsets,
  the default humanoid of :func:`~simxr_bench.sim.humanoid.humanoid_for`);
* **height**: the headset poses are shifted vertically (one constant per
  sequence, :func:`height_shift`) so that the head implied by frame 0's headset
  (``T_world_headset @ T_head_headset^-1``) stands at the mean body's standing head
  height (:func:`standing_head_height`, computed from :func:`standing_pose`;
  1.513 m for the mean body, where SimXR's code uses 1.5 m). Relative motion is
  unchanged; ground-truth joints, where a recording has them, are shifted by the
  same constant for scoring;
* **reference** (what only the evaluator holds; the method sees the headset and its
  simulated body): at every frame the mean body's standing pose placed under the
  headset (:func:`reference_under_headset`): its implied head's position in the
  horizontal plane and its heading, feet on the floor. The humanoid starts from
  frame 0 of it (and is reset to it after a fall); its ``headset`` is the real
  (shifted) headset pose, which SimXR's success rule compares the simulated
  headset with (within 0.5 m at every frame).

World frame: z up, floor z = 0, metres; poses ``T_world_headset`` [T, 4, 4] in the
rig's headset frame (Aria CPF axes: x left, y up, z forward).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from simxr_data.builtin.controls_ik import pose_from_controls
from simxr_data.builtin.dimensions import BodyPlan, standing_controls
from simxr_data.errors import InputError
from simxr_data.skeleton import DEFAULT_SKELETON, JOINT_INDEX, Skeleton

from .humanoid import humanoid_for
from .reference import ReferenceMotion
from .spec import CONTROL_HZ

MEAN_SKELETON: Skeleton = DEFAULT_SKELETON
HEAD = JOINT_INDEX["Head"]
PROTOCOLS = ("synthetic", "real")


@dataclass(frozen=True, eq=False)
class StandingPose:
    """A body standing relaxed at the origin, facing +x (world frame, m)."""

    skeleton: Skeleton
    root_translation: np.ndarray  # [3] Pelvis position
    local_quats: np.ndarray  # [24, 4] (x, y, z, w)
    joints: np.ndarray  # [24, 3] joint positions

    @property
    def head_height(self) -> float:
        """z of the Head joint (m)."""
        return float(self.joints[HEAD, 2])


_STANDING: dict[bytes, StandingPose] = {}


def standing_pose(skeleton: Skeleton | None = None) -> StandingPose:
    """The relaxed standing pose of ``skeleton`` (default: the mean body): straight
    back and head, arms hanging (the built-in generator's neutral standing pose),
    lifted as the simulator's references are so that no collision geom is inside the
    floor (the lower sole on z = 0). Computed once per skeleton."""
    skeleton = skeleton or MEAN_SKELETON
    key = np.ascontiguousarray(skeleton.offsets).tobytes()
    if key not in _STANDING:
        clip = pose_from_controls(standing_controls(BodyPlan(skeleton), 2), CONTROL_HZ, skeleton, {})
        ref = ReferenceMotion.from_arrays(
            clip.root_translation, clip.local_quats, CONTROL_HZ, skeleton, "standing", humanoid=humanoid_for(skeleton)
        )
        _STANDING[key] = StandingPose(
            skeleton, ref.qpos[0, :3].copy(), clip.local_quats[0].copy(), ref.body_pos[0].copy()
        )
    return _STANDING[key]


def standing_head_height(skeleton: Skeleton | None = None) -> float:
    """The Head joint's height (m) of :func:`standing_pose` (1.513 m for the mean body)."""
    return standing_pose(skeleton).head_height


def implied_head(T_world_headset: np.ndarray, T_head_headset: np.ndarray) -> np.ndarray:
    """T_world_head [..., 4, 4] of a head wearing the headset with the mount ``T_head_headset``."""
    return np.asarray(T_world_headset) @ np.linalg.inv(np.asarray(T_head_headset, dtype=np.float64))


def height_shift(T_world_headset: np.ndarray, T_head_headset: np.ndarray, skeleton: Skeleton | None = None) -> float:
    """The vertical shift (m) that puts frame 0's implied head at the standing head height."""
    return standing_head_height(skeleton) - float(implied_head(T_world_headset[0], T_head_headset)[2, 3])


def shift_up(T_world: np.ndarray, dz: float) -> np.ndarray:
    """Poses [..., 4, 4] moved up by ``dz`` (m)."""
    out = np.array(T_world, dtype=np.float64, copy=True)
    out[..., 2, 3] += dz
    return out


def head_headings(T_world_head: np.ndarray) -> np.ndarray:
    """Heading (rad, about z, continuous) of heads [T, 4, 4]: the direction of the Head
    frame's x axis (forward) in the horizontal plane; where it points straight up or
    down the previous heading is kept."""
    forward = T_world_head[:, :2, 0]
    norm = np.linalg.norm(forward, axis=-1)
    yaw = np.arctan2(forward[:, 1], forward[:, 0])
    ok = norm > 1e-3
    if not ok.any():
        return np.zeros(len(yaw))
    first = int(np.argmax(ok))
    for t in range(len(yaw)):
        if not ok[t]:
            yaw[t] = yaw[t - 1] if t > 0 else yaw[first]
    return np.unwrap(yaw)


def reference_under_headset(
    T_world_headset: np.ndarray,
    T_head_headset: np.ndarray,
    name: str = "headset",
    skeleton: Skeleton | None = None,
    fps: float = CONTROL_HZ,
) -> ReferenceMotion:
    """The protocol's reference (module doc): at every frame the standing pose turned to
    the implied head's heading and moved so its head is under the implied head (same x,
    y), feet on the floor; ``headset`` = ``T_world_headset`` itself [T, 4, 4]."""
    poses = np.asarray(T_world_headset, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or poses.shape[0] < 2:
        raise InputError(None, f"{name}: expected headset poses [T >= 2, 4, 4], got {poses.shape}")
    if not np.isfinite(poses).all():
        raise InputError(None, f"{name}: headset poses hold NaN or infinite values")
    skeleton = skeleton or MEAN_SKELETON
    pose = standing_pose(skeleton)
    head = implied_head(poses, T_head_headset)
    yaw = head_headings(head)
    turn = Rotation.from_euler("z", yaw[:, None])
    head_from_root = pose.joints[HEAD] - pose.root_translation  # facing +x
    root = np.empty((len(yaw), 3))
    root[:, :2] = head[:, :2, 3] - turn.apply(head_from_root)[:, :2]
    root[:, 2] = pose.root_translation[2]
    quats = np.tile(pose.local_quats, (len(yaw), 1, 1))
    quats[:, 0] = (turn * Rotation.from_quat(pose.local_quats[0])).as_quat()
    ref = ReferenceMotion.from_arrays(
        root, quats, fps, skeleton, name, np.asarray(T_head_headset, np.float64), humanoid_for(skeleton)
    )
    return replace(ref, headset=poses.copy())


__all__ = [
    "MEAN_SKELETON",
    "PROTOCOLS",
    "StandingPose",
    "head_headings",
    "height_shift",
    "implied_head",
    "reference_under_headset",
    "shift_up",
    "standing_head_height",
    "standing_pose",
]
