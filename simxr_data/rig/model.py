"""The rig model: which cameras a headset has, where they sit, and how it is worn.

Frames (all right-handed, metres; transforms are 4x4 numpy arrays named
``T_a_b``, mapping b-frame points into frame a):

* camera: OpenCV / Aria, x right, y down, z forward (see :mod:`simxr_data.cameras`);
* headset: Aria CPF style, x left, y up, z forward, origin given by the rig
  (Aria: the central pupil frame, between the eyes);
* head: the skeleton's Head joint frame; at rest it is aligned with the world:
  x forward, y left, z up.

So the rotation of a level headset on a head at rest is fixed,
``R_head_headset = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]`` (headset x = head y,
headset y = head z, headset z = head x), the quaternion (x, y, z, w) =
(0.5, 0.5, 0.5, 0.5) (:data:`Q_HEAD_HEADSET_LEVEL`); the mount's translation
puts the headset at the eyes, in front of and above the Head joint.

Files are read and written by :mod:`simxr_data.rig.files` (validation in
:mod:`simxr_data.rig.schema`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..cameras import CameraModel
from ..cameras.rotate import turn_camera, turn_rotation
from ..errors import InputError
from ..rotations import rotmat_to_quat
from ..skeleton import DEFAULT_SKELETON, JOINT_INDEX, JOINT_NAMES
from .vignetting import VignettingProfile

Q_HEAD_HEADSET_LEVEL: tuple[float, float, float, float] = (0.5, 0.5, 0.5, 0.5)
#: midpoint of the eyes in the Head joint frame (m) for the default (PHC mean-shape)
#: body: about 9 cm in front of and 8 cm above the joint. An estimate, not a measurement;
#: rigs put their headset origin relative to it.
EYES_IN_HEAD_M: tuple[float, float, float] = (0.09, 0.0, 0.08)
BODY_VIEW_MARGIN_RAD = math.radians(60.0)  # see check_camera_sees_body


#: the package that holds the shipped rigs: the top-level ``camera_rigs/`` folder, installed with
#: the toolkit (a data package; see camera_rigs/README.md)
RIGS_PACKAGE = "camera_rigs"


def rigs_folder() -> Path:
    """The folder of the shipped rigs and vignetting profiles (``camera_rigs/``, installed with the package)."""
    try:
        return Path(str(resources.files(RIGS_PACKAGE)))
    except ModuleNotFoundError:  # an install made before camera_rigs/ existed (e.g. an old editable one)
        raise InputError(
            RIGS_PACKAGE,
            "the shipped rigs are not installed: reinstall the toolkit (pip install -e . or pip install .)",
        ) from None


def packaged_file(filename: str) -> Path:
    """Path of a file in the shipped rigs' folder ``camera_rigs/`` (rigs, vignetting profiles)."""
    return rigs_folder() / filename


def shipped_rig_names() -> tuple[str, ...]:
    """Names of the shipped rigs: the ``*.yaml`` file names in ``camera_rigs/``, sorted, without the suffix.
    A rig file added there is found by its name; no list of names is kept in code."""
    return tuple(sorted(p.stem for p in rigs_folder().glob("*.yaml")))


# ------------------------------------------------------------------ transforms
def make_transform(translation: Iterable[float], quaternion_xyzw: Iterable[float]) -> np.ndarray:
    """4x4 rigid transform from a translation (m) and a unit quaternion (x, y, z, w)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(np.asarray(list(quaternion_xyzw), dtype=np.float64)).as_matrix()
    T[:3, 3] = np.asarray(list(translation), dtype=np.float64)
    return T


def transform_parts(T: np.ndarray) -> tuple[list[float], list[float]]:
    """(translation, quaternion x, y, z, w with w >= 0) of a 4x4 rigid transform."""
    return [float(v) for v in T[:3, 3]], [float(v) for v in rotmat_to_quat(T[:3, :3])]


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a 4x4 rigid transform."""
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


# ------------------------------------------------------------------ data
@dataclass(frozen=True, eq=False)
class RigCamera:
    """One camera of a rig: its model and its pose ``T_headset_camera`` (4x4).

    Compared by identity (it holds an array); compare ``camera`` and the poses.
    """

    label: str
    camera: CameraModel
    T_headset_camera: np.ndarray

    @property
    def position(self) -> np.ndarray:
        """Camera centre in the headset frame (m)."""
        return self.T_headset_camera[:3, 3].copy()

    @property
    def optical_axis(self) -> np.ndarray:
        """Unit optical axis (camera +z) in the headset frame."""
        return self.T_headset_camera[:3, 2].copy()

    def rescaled(self, size: tuple[int, int]) -> RigCamera:
        """The same camera with its image resampled to ``size`` (uniform scale)."""
        if tuple(size) == self.camera.size:
            return self
        return replace(self, camera=self.camera.rescale(size[0] / self.camera.width, new_size=size))


@dataclass(frozen=True)
class RenderSettings:
    """Default render settings: draw at ``size``, store at ``output_size`` (pixels)."""

    size: tuple[int, int] = (640, 480)
    output_size: tuple[int, int] = (160, 120)
    monochrome: bool = True


@dataclass(frozen=True, eq=False)
class Rig:
    """A headset: cameras in the headset frame and the mount ``T_head_headset``."""

    name: str
    cameras: tuple[RigCamera, ...]
    T_head_headset: np.ndarray
    render: RenderSettings = field(default_factory=RenderSettings)
    description: str = ""
    source: str = ""
    #: the cameras' measured vignetting (one radial profile for all of them), None if unknown
    vignetting_profile: VignettingProfile | None = None

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(c.label for c in self.cameras)

    def camera(self, label: str) -> RigCamera:
        for c in self.cameras:
            if c.label == label:
                return c
        raise KeyError(f"rig {self.name!r} has no camera {label!r}; cameras: {self.labels}")

    def T_head_camera(self, label: str) -> np.ndarray:
        """Pose of a camera in the Head joint frame (4x4)."""
        return self.T_head_headset @ self.camera(label).T_headset_camera

    def rescaled(self, size: tuple[int, int]) -> Rig:
        """All cameras resampled to ``size`` (e.g. ``render.size`` or ``render.output_size``)."""
        return replace(self, cameras=tuple(c.rescaled(size) for c in self.cameras))

    def vignetting(self, label: str, size: tuple[int, int]) -> np.ndarray | None:
        """Gain image [h, w] float32 in [0, 1] of camera ``label`` at image ``size`` (w, h) px,
        from the rig's measured radial profile about the camera's principal point (pixel
        centres at integer coordinates); None when the rig has no measured profile."""
        if self.vignetting_profile is None:
            return None
        return self.vignetting_profile.gain_image(self.camera(label).rescaled(size).camera)


# ------------------------------------------------------------------ upright images
def upright_turns(T_headset_camera: np.ndarray) -> int:
    """Clockwise quarter turns that make a camera's image rows run down: the turned
    image's +v axis nearest the headset's down (-y). Aria's SLAM cameras are mounted
    sideways (image +u points down), so their images need one turn."""
    down = np.array([0.0, -1.0, 0.0])
    scores = [float(down @ (T_headset_camera[:3, :3] @ turn_rotation(k).T)[:, 1]) for k in range(4)]
    return int(np.argmax(scores))


def upright_rig(rig: Rig) -> tuple[Rig, dict[str, int]]:
    """``rig`` with every camera's image turned upright (exact models, see
    :mod:`simxr_data.cameras.rotate`; render sizes turned with them), and the clockwise
    quarter turns per camera label. Raises ValueError for a rig whose cameras would end up
    in both landscape and portrait (a rig has one image size)."""
    cameras, turns = [], {}
    for c in rig.cameras:
        k = upright_turns(c.T_headset_camera)
        camera, R = turn_camera(c.camera, k)
        T = c.T_headset_camera.copy()
        T[:3, :3] = T[:3, :3] @ R.T
        cameras.append(RigCamera(c.label, camera, T))
        turns[c.label] = k
    if len({k % 2 for k in turns.values()}) > 1:
        raise ValueError(f"rig {rig.name!r}: upright images would mix landscape and portrait ({turns})")
    render = rig.render
    if next(iter(turns.values())) % 2:
        render = replace(render, size=render.size[::-1], output_size=render.output_size[::-1])
    return replace(rig, cameras=tuple(cameras), render=render), turns


# ------------------------------------------------------------------ body check
# trunk and legs (the arms move everywhere; the neck is too close to the cameras)
_BODY_JOINTS = JOINT_NAMES[: JOINT_NAMES.index("Neck")]  # Pelvis to Chest: the trunk and legs


def body_view_angle(T_head_camera: np.ndarray) -> float:
    """Smallest angle (rad) between the optical axis and the ray to a trunk or leg joint.

    The body is the default skeleton at rest, seen from a camera posed
    ``T_head_camera`` relative to the Head joint (whose frame, at rest, has the
    world's axes).
    """
    rest = DEFAULT_SKELETON.rest_positions()
    joints = rest[[JOINT_INDEX[n] for n in _BODY_JOINTS]] - rest[JOINT_INDEX["Head"]]
    T = invert(T_head_camera)
    p = joints @ T[:3, :3].T + T[:3, 3]
    return float(np.min(np.arctan2(np.linalg.norm(p[:, :2], axis=1), p[:, 2])))


def check_camera_sees_body(rig: Rig, path: str | Path | None = None) -> None:
    """Raise InputError for a camera looking nowhere near the body.

    "Near" means some trunk or leg joint of the rest pose lies within the
    camera's maximum ray angle plus :data:`BODY_VIEW_MARGIN_RAD` (60 degrees),
    i.e. the camera would see the body with the head bent by up to about 60
    degrees. XR tracking cameras often see the body only then (Quest's upper
    pair: 119 degrees at rest), but a camera pointing straight up (162) cannot.
    """
    for c in rig.cameras:
        angle = body_view_angle(rig.T_head_camera(c.label))
        limit = c.camera.max_ray_angle + BODY_VIEW_MARGIN_RAD
        if angle > limit:
            raise InputError(
                path,
                f"camera {c.label!r}: field 'T_headset_camera': the camera looks nowhere near "
                f"the body (nearest joint {math.degrees(angle):.0f} deg off axis, more than "
                f"max_ray_angle + 60 = {math.degrees(limit):.0f} deg); check the rotation and "
                f"T_head_headset",
            )
