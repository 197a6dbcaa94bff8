"""Camera rigs: which cameras a headset has, where they sit, how it is worn, in one package.

* :mod:`~simxr_data.rig.model` - :class:`Rig`, :class:`RigCamera`, the mount, frames and
  transforms, upright images, the body check (conventions: docs/cameras.md);
* :mod:`~simxr_data.rig.schema` - the rig file schema ``simxr-rig/1``, validated with
  pydantic into one-line errors naming the file, the camera and the key path;
* :mod:`~simxr_data.rig.files` - the shipped rigs and YAML loading and saving;
* :mod:`~simxr_data.rig.vignetting` - a rig's measured radial vignetting profile;
* :mod:`~simxr_data.rig.aria` - Aria device calibrations (factory JSON, MPS online
  calibration) into rigs, through projectaria_tools where it is installed;
* :mod:`~simxr_data.rig.diagram` - text summary and PNG of a rig (imported on demand:
  matplotlib is slow to import);
* ``data/`` - the shipped rigs (``quest2.yaml``, ``aria.yaml``, ``unrealego.yaml``) and
  the Aria SLAM cameras' vignetting profile (``aria_slam_vignetting.json``).
"""

from __future__ import annotations

from .aria import rig_from_aria_calibration
from .files import dump_rig, load_rig, resolve_rig_path, save_rig, shipped_rig_path
from .model import (
    BODY_VIEW_MARGIN_RAD,
    EYES_IN_HEAD_M,
    Q_HEAD_HEADSET_LEVEL,
    SHIPPED_RIGS,
    RenderSettings,
    Rig,
    RigCamera,
    body_view_angle,
    check_camera_sees_body,
    invert,
    make_transform,
    packaged_file,
    transform_parts,
    upright_rig,
    upright_turns,
)
from .schema import (
    MAX_CAMERA_OFFSET_M,
    MAX_HEADSET_OFFSET_M,
    QUATERNION_TOLERANCE,
    SCHEMA,
    load_profile,
    profile_from_dict,
    rig_from_dict,
    rig_to_dict,
)
from .vignetting import VignettingProfile

__all__ = [
    "BODY_VIEW_MARGIN_RAD",
    "EYES_IN_HEAD_M",
    "MAX_CAMERA_OFFSET_M",
    "MAX_HEADSET_OFFSET_M",
    "QUATERNION_TOLERANCE",
    "Q_HEAD_HEADSET_LEVEL",
    "SCHEMA",
    "SHIPPED_RIGS",
    "RenderSettings",
    "Rig",
    "RigCamera",
    "VignettingProfile",
    "body_view_angle",
    "check_camera_sees_body",
    "dump_rig",
    "invert",
    "load_profile",
    "load_rig",
    "make_transform",
    "packaged_file",
    "profile_from_dict",
    "resolve_rig_path",
    "rig_from_aria_calibration",
    "rig_from_dict",
    "rig_to_dict",
    "save_rig",
    "shipped_rig_path",
    "transform_parts",
    "upright_rig",
    "upright_turns",
]
