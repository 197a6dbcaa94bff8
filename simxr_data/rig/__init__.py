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
The shipped rigs and the Aria SLAM cameras' vignetting profile live in the top-level
``camera_rigs/`` folder (installed with the package; camera_rigs/README.md); ``--rig NAME``
finds any ``camera_rigs/NAME.yaml``.
"""

from __future__ import annotations

from .aria import rig_from_aria_calibration
from .files import dump_rig, load_rig, resolve_rig_path, save_rig, shipped_rig_path
from .model import (
    BODY_VIEW_MARGIN_RAD,
    EYES_IN_HEAD_M,
    Q_HEAD_HEADSET_LEVEL,
    RIGS_PACKAGE,
    RenderSettings,
    Rig,
    RigCamera,
    body_view_angle,
    check_camera_sees_body,
    invert,
    make_transform,
    packaged_file,
    rigs_folder,
    shipped_rig_names,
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
    "RIGS_PACKAGE",
    "SCHEMA",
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
    "rigs_folder",
    "save_rig",
    "shipped_rig_names",
    "shipped_rig_path",
    "transform_parts",
    "upright_rig",
    "upright_turns",
]
