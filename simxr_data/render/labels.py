"""Per-camera joint labels: where each joint projects, whether it is in frame and visible.

* **in frame**: the camera's model says it sees the joint (ray angle, valid
  radius, image bounds; :meth:`CameraModel.valid`).
* **visible**: in frame, and one of the joint's own *adjacent body segments*
  (:data:`ADJACENT_SEGMENTS`) is drawn at the joint's pixel, within
  :data:`VISIBLE_RADIUS_PX` output pixels of it (read from the body-segment
  rendering of the tile that serves the pixel, at render resolution; see
  :meth:`~.backend.PyrenderBackend.read_segments`). Another segment there
  (a hand over the knee, the torso over a hand behind the back) or nothing
  there makes it occluded. So a joint under its own limb's skin is visible, as
  one sees one's ankle under the shin and one's elbow under the forearm.
* **visible_depth** (the rule before the segment rendering, kept as a second
  flag): in frame, the body surface seen at the joint's pixel (depth read from
  the rendered tile) is no nearer than the joint minus its depth under the skin
  (``RiggedBody.joint_depth``), and the stored body mask covers the joint's
  output pixel. It counts the joint's own limb as an occluder wherever the
  limb is thicker in front of the joint than that depth (knees and ankles
  seen from above), so it is much stricter.

Adjacent segments: the body's vertex segments are SMPL-24 joint indices
(``RiggedBody.surface.group``): segment ``j`` is the part that turns with joint
``j``, the bone from ``j`` towards its children, so the two segments that meet
at joint ``j`` are its own and its parent's (knee: shin and thigh; ankle: foot
and shin; wrist: hand and forearm; toe: toes and foot; hand: fingers and
palm). Two joints take more:

* the root (Pelvis) has no parent: its own segment and the three that hang
  from it (both thighs, the lower back);
* the shoulders also take the Chest: between chest and upper arm lies only the
  thin collar (Thorax) segment (39 of the Anny mesh's 13718 vertices), so the
  skin over a shoulder is mostly the chest's and the upper arm's.

The Neck does not take the Head in: the chin in front of the neck is what
hides one's neck from one's own eyes, an occlusion as users mean it.

Pixels are in output-image coordinates (pixel centres at integers); ranges
are distances from the camera centre (m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..cameras.base import CameraModel
from ..skeleton import JOINT_INDEX, JOINT_NAMES, NUM_JOINTS, PARENTS

#: how near the joint's pixel an adjacent segment must be drawn for the joint to be visible
#: (output px; read at render resolution, where a tile pixel is at most this small)
VISIBLE_RADIUS_PX = 1.0


def _adjacent_segments() -> tuple[tuple[int, ...], ...]:
    out = []
    for j, name in enumerate(JOINT_NAMES):
        if PARENTS[j] < 0:  # the root: its own segment and those hanging from it
            seg = (j, *(c for c in range(NUM_JOINTS) if PARENTS[c] == j))
        else:
            seg = (j, PARENTS[j])
        if name.endswith("_Shoulder"):  # past the thin collar segment: the chest's skin too
            seg += (JOINT_INDEX["Chest"],)
        out.append(tuple(sorted(seg)))
    return tuple(out)


#: per joint, the body segments (SMPL-24 joint indices) whose drawing at the joint's pixel
#: makes it visible (see the module doc)
ADJACENT_SEGMENTS: tuple[tuple[int, ...], ...] = _adjacent_segments()
_ADJACENT = np.zeros((NUM_JOINTS, 256), dtype=bool)  # [joint, segment + 1]; column 0: nothing
for _j, _segments in enumerate(ADJACENT_SEGMENTS):
    _ADJACENT[_j, np.asarray(_segments) + 1] = True


@dataclass(frozen=True, eq=False)
class CameraLabels:
    """One camera's joint labels: uv [24, 2] (output px), in_frame [24], visible [24],
    range [24] (m from the camera centre), visible_depth [24] (the depth-test flag; see
    the module doc). All flags bool. ``visible_depth`` left out (labels that come from no
    segment rendering, e.g. real recordings) is a copy of ``visible``."""

    uv: np.ndarray
    in_frame: np.ndarray
    visible: np.ndarray
    range: np.ndarray
    visible_depth: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.visible_depth is None:
            object.__setattr__(self, "visible_depth", np.array(self.visible, dtype=bool))


@dataclass(frozen=True, eq=False)
class JointProjection:
    """Joints seen from one camera: ``points`` [24, 3] in the camera frame, ``uv`` [24, 2]
    at the output size, ``uv_render`` [24, 2] at the render size, ``in_frame`` [24]
    (each with a leading frame axis [T, ...] for a whole sequence)."""

    points: np.ndarray
    uv: np.ndarray
    uv_render: np.ndarray
    in_frame: np.ndarray

    def frame(self, t: int) -> JointProjection:
        """Frame ``t`` of a projection of many frames (fields with a leading frame axis)."""
        return JointProjection(self.points[t], self.uv[t], self.uv_render[t], self.in_frame[t])


def _pixel_valid(camera: CameraModel, uv: np.ndarray) -> np.ndarray:
    """numpy twin of :meth:`CameraModel.pixel_valid` (image bounds and valid radius), uv [..., 2]."""
    u, v = uv[..., 0], uv[..., 1]
    ok = (u >= -0.5) & (u <= camera.width - 0.5) & (v >= -0.5) & (v <= camera.height - 0.5)
    if camera.valid_radius is not None:
        cx, cy = camera.principal_point
        ok &= (u - cx) ** 2 + (v - cy) ** 2 <= camera.valid_radius**2
    return ok


def project_joints(
    joints_world: np.ndarray, T_world_camera: np.ndarray, camera_out: CameraModel, camera_render: CameraModel
) -> JointProjection:
    """Joints [..., 24, 3] (world) in one camera's frame and images, for camera poses
    [..., 4, 4] (the same leading shape, or none: e.g. all frames of a sequence at once,
    one call to the camera model; :meth:`JointProjection.frame` picks one frame).

    One projection at the render size; the output pixels follow from the
    uniform rescale (u' = s (u + 0.5) - 0.5), exactly as the rescaled model
    would give them; in frame = within the max ray angle and a valid output pixel.
    """
    R, t = T_world_camera[..., :3, :3], T_world_camera[..., None, :3, 3]
    p = (joints_world - t) @ R
    uv_r = np.asarray(camera_render.project(p))
    s = camera_out.width / camera_render.width
    uv = s * (uv_r + 0.5) - 0.5
    angle = np.arctan2(np.linalg.norm(p[..., :2], axis=-1), p[..., 2])
    in_frame = (angle <= camera_out.max_ray_angle) & _pixel_valid(camera_out, uv) & np.isfinite(uv).all(-1)
    return JointProjection(p, uv, uv_r, in_frame)


def segment_window_radius(scale: float) -> tuple[int, float]:
    """The half-size (px) of the square window of segments read around a joint's render
    pixel, and the radius (px) of the disc in it that counts, for renders ``scale`` times
    the output size (:data:`VISIBLE_RADIUS_PX` output px)."""
    radius = VISIBLE_RADIUS_PX * max(float(scale), 1.0)
    return math.ceil(radius - 1e-9), radius


def adjacent_drawn(windows: np.ndarray, radius: float) -> np.ndarray:
    """[24] bool: whether one of each joint's :data:`ADJACENT_SEGMENTS` is drawn within
    ``radius`` px of the centre of its window of segments ``windows`` [24, S, S] (segment
    ids, -1 = nothing; as :meth:`~.backend.PyrenderBackend.read_segments` reads them)."""
    half = windows.shape[1] // 2
    d = np.arange(-half, half + 1)
    disc = d[:, None] ** 2 + d[None, :] ** 2 <= radius**2 + 1e-9
    codes = windows[:, disc].astype(np.intp) + 1  # [24, n], 0 = nothing
    return np.take_along_axis(_ADJACENT, codes, axis=1).any(axis=1)


def joint_labels(
    proj: JointProjection,
    surface_range: np.ndarray,
    mask_out: np.ndarray,
    joint_depth: np.ndarray,
    adjacent: np.ndarray | None = None,
) -> CameraLabels:
    """Labels from a projection, the rendered range at each joint's pixel [24] (m, 0 = no
    body there), the output body mask [h, w] bool and whether an adjacent segment is drawn
    at each joint's pixel [24] bool (:func:`adjacent_drawn`; None: no segment rendering,
    ``visible`` is then the depth test's flag). See the module doc."""
    dist = np.linalg.norm(proj.points, axis=1)
    h, w = mask_out.shape
    cols = np.clip(np.rint(proj.uv[:, 0]).astype(int), 0, w - 1)
    rows = np.clip(np.rint(proj.uv[:, 1]).astype(int), 0, h - 1)
    seen = (surface_range > 0) & (surface_range >= dist - joint_depth)
    visible_depth = proj.in_frame & seen & mask_out[rows, cols]
    visible = visible_depth if adjacent is None else proj.in_frame & adjacent
    return CameraLabels(proj.uv, proj.in_frame, visible, dist, visible_depth)


#: the per-joint flags :class:`VisibilityCounts` counts
VISIBILITY_FLAGS = ("in_frame", "visible", "visible_depth")


@dataclass
class VisibilityCounts:
    """Per-joint counts over the frames of a rig's cameras: in how many frames each joint
    was in frame, visible and visible by the depth test (:data:`VISIBILITY_FLAGS` of
    :class:`CameraLabels`), per camera (``per_camera`` [3, V, 24]) and over the rig, in at
    least one camera (``rig`` [3, 24]). :meth:`as_dict` is what a sequence's row carries
    (``"visibility"``), summed into dataset.json's shares by
    :func:`~simxr_data.shards.index.joint_visibility`."""

    cameras: tuple[str, ...]
    frames: int = field(default=0, init=False)
    per_camera: np.ndarray = field(init=False)
    rig: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.cameras = tuple(self.cameras)
        self.per_camera = np.zeros((len(VISIBILITY_FLAGS), len(self.cameras), NUM_JOINTS), dtype=np.int64)
        self.rig = np.zeros((len(VISIBILITY_FLAGS), NUM_JOINTS), dtype=np.int64)

    def add(self, labels: dict[str, CameraLabels]) -> None:
        """Count one frame: every camera's labels (camera label -> labels)."""
        flags = np.array([[getattr(labels[c], f) for c in self.cameras] for f in VISIBILITY_FLAGS], dtype=bool)
        self.per_camera += flags
        self.rig += flags.any(axis=1)
        self.frames += 1

    def as_dict(self) -> dict:
        """Plain JSON values: ``{"frames": n, "cameras": {camera: {flag: [24 counts]}},
        "rig": {flag: [24 counts]}}``."""
        return {
            "frames": self.frames,
            "cameras": {
                c: {f: self.per_camera[k, v].tolist() for k, f in enumerate(VISIBILITY_FLAGS)}
                for v, c in enumerate(self.cameras)
            },
            "rig": {f: self.rig[k].tolist() for k, f in enumerate(VISIBILITY_FLAGS)},
        }
