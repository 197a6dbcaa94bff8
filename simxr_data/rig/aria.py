"""Import an Aria device calibration (factory JSON or MPS online calibration) into a Rig.

Accepted inputs:

* a factory calibration JSON (as in VRS files and projectaria_tools' test data):
  ``{"CameraCalibrations": [...], "DeviceClassInfo": {...}, "Serial": ...}``;
* an MPS online calibration: a ``.jsonl`` file with one record per line
  (``{"tracking_timestamp_us": ..., "CameraCalibrations": [...], ...}``; records
  before June 2023 hold the calibrations as a quoted string), or one such record
  as a JSON file. ``record`` picks the line (default: the first).

Each camera entry has ``Label``, ``Projection: {Name, Params}``,
``T_Device_Camera: {Translation, UnitQuaternion: [w, [x, y, z]]}`` and maybe
``ConfigData: {ImageWidth, ImageHeight, MaxSolidAngle, ValidRadius}``; without
ConfigData the sensor specs of the label apply (:data:`SENSOR_SPECS`), as in
projectaria_tools. Parameters are copied verbatim.

The rig's headset frame is Aria's CPF (central pupil frame, x left, y up,
z forward), placed as projectaria_tools defines it: T_device_cpf =
T_device_slamleft * T_slamleft_cpf, the last from Aria Gen1's CAD extrinsics for
the device subtype (DeviceClassInfo.BuildVersion). For a factory file the device
frame is camera-slam-left, so this is exactly projectaria's
``DeviceCalibration.get_transform_device_cpf()``.

Two readers give the same rig (tests/simxr_data/rig/test_rigs.py compares them on a real factory
calibration): where projectaria_tools is installed
(https://github.com/facebookresearch/projectaria_tools) its
``device_calibration_from_json_string`` reads the cameras and supplies the CAD CPF;
elsewhere this module's own reader and :data:`CAD_T_SLAMLEFT_CPF` do. The own reader
always checks the file first, for one-line errors naming the camera and the field.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..cameras import CameraModel, CameraParameterError, make_camera
from ..errors import InputError
from .model import (
    EYES_IN_HEAD_M,
    Q_HEAD_HEADSET_LEVEL,
    Rig,
    RigCamera,
    check_camera_sees_body,
    invert,
    make_transform,
)

DEFAULT_CAMERAS: tuple[str, ...] = ("camera-slam-left", "camera-slam-right")
ORIGIN_LABEL = "camera-slam-left"
DEFAULT_SUBTYPE = "DVT-S"

#: projectaria projection model name -> ours
PROJECTION_MODELS = {
    "FisheyeRadTanThinPrism": "fisheye624",
    "KannalaBrandtK3": "kb4",
    "Linear": "pinhole",
}

#: projectaria_tools' CameraModelType names -> ours (for the projectaria parser)
PROJECTARIA_MODELS = {
    "FISHEYE624": "fisheye624",
    "FISHEYE62": "fisheye62",
    "KANNALA_BRANDT_K3": "kb4",
    "LINEAR": "pinhole",
}
PARSERS: tuple[str, ...] = ("auto", "projectaria", "own")

#: Aria Gen1 sensor specs by label: image size (px), valid radius (px), max ray angle (rad),
#: as projectaria_tools assigns them when it parses a calibration.
SENSOR_SPECS: dict[str, tuple[tuple[int, int], float | None, float]] = {
    "camera-slam-left": ((640, 480), 330.0, 1.4),
    "camera-slam-right": ((640, 480), 330.0, 1.4),
    "camera-rgb": ((2880, 2880), 1415.0, 1.0),
    "camera-et-left": ((640, 480), None, 0.75),
    "camera-et-right": ((640, 480), None, 0.75),
}

#: T_slamleft_cpf from Aria Gen1 CAD, per device subtype: translation (m), quaternion (x, y, z, w).
#: Values as projectaria_tools 2.3 reports them (a test checks them against it).
CAD_T_SLAMLEFT_CPF: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "DVT-S": (
        (0.0049529584653817404, -0.04914836817050788, -0.04918546136427321),
        (0.20968650730402066, -0.24474170230353257, 0.6753010941650869, 0.6634014621838322),
    ),
    "DVT-L": (
        (0.004993020020503572, -0.05146009007281111, -0.04994988069828615),
        (0.20968650730402066, -0.24474170230353257, 0.6753010941650869, 0.6634014621838322),
    ),
}


def _fix_old_online_string(text: str) -> str:
    """Pre-June-2023 online records quote Python-style dicts: make them JSON."""
    return text.replace("True", "true").replace("False", "false").replace("'", '"')


def read_calibration_record(path: str | Path, record: int = 0) -> dict[str, Any]:
    """The calibration dict of a factory JSON, an online JSON record or a JSONL line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(path, f"cannot read: {err}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError:
        lines = [ln for ln in text.splitlines() if ln.strip()]
        if not lines:
            raise InputError(path, "empty file") from None
        if not 0 <= record < len(lines):
            raise InputError(path, f"record {record} requested, the file has {len(lines)}") from None
        try:
            doc = json.loads(lines[record])
        except json.JSONDecodeError as err:
            raise InputError(path, f"neither JSON nor JSON lines: {err}") from None
    if isinstance(doc, list):  # a JSON array of online records
        if not 0 <= record < len(doc):
            raise InputError(path, f"record {record} requested, the file has {len(doc)}")
        doc = doc[record]
    if not isinstance(doc, dict) or "CameraCalibrations" not in doc:
        raise InputError(path, "not an Aria calibration: no 'CameraCalibrations'")
    cams = doc["CameraCalibrations"]
    if isinstance(cams, str):
        try:
            doc = {**doc, "CameraCalibrations": json.loads(_fix_old_online_string(cams))}
        except json.JSONDecodeError as err:
            raise InputError(path, f"field 'CameraCalibrations': unreadable string: {err}") from None
    if not isinstance(doc["CameraCalibrations"], list):
        raise InputError(path, "field 'CameraCalibrations': must be a list")
    return doc


def _device_transform(entry: Any, path: Path, label: str) -> np.ndarray:
    try:
        tr = entry["T_Device_Camera"]
        t = [float(v) for v in tr["Translation"]]
        w, xyz = tr["UnitQuaternion"]
        q = [float(v) for v in xyz] + [float(w)]
        if len(t) != 3 or len(q) != 4:
            raise ValueError("wrong length")
    except (KeyError, TypeError, ValueError) as err:
        raise InputError(
            path,
            f"camera {label!r}: field 'T_Device_Camera': expected Translation [3] and "
            f"UnitQuaternion [w, [x, y, z]] ({err})",
        ) from None
    if abs(np.linalg.norm(q) - 1.0) > 1e-6:
        raise InputError(path, f"camera {label!r}: field 'T_Device_Camera.UnitQuaternion': not unit")
    return make_transform(t, q)


def _image_size(
    doc: dict, index: int, label: str, size: tuple[int, int], radius: float | None, path: Path
) -> tuple[tuple[int, int], float | None]:
    """(size, valid radius) with an online calibration's ``ImageSizes`` (MPS 1.1 on) applied:
    the sensor spec's valid radius scaled to the stated width."""
    if "ImageSizes" not in doc:
        return size, radius
    try:
        new = tuple(int(v) for v in doc["ImageSizes"][index])
    except (IndexError, TypeError, ValueError):
        raise InputError(path, f"field 'ImageSizes': no [width, height] for {label!r}") from None
    return new, None if radius is None else float(radius) * new[0] / size[0]


def _make(
    label: str,
    model: str,
    params: Sequence[float],
    size: tuple[int, int],
    angle: float,
    radius: float | None,
    path: Path,
) -> CameraModel:
    try:
        return make_camera(model, params, size, angle, radius)
    except CameraParameterError as err:
        raise InputError(
            path,
            f"camera {label!r}: field 'Projection.Params': {err.problem}"
            if err.field == "params"
            else f"camera {label!r}: {err}",
        ) from None


def _camera(doc: dict, index: int, path: Path) -> tuple[CameraModel, np.ndarray]:
    """The own parser: camera ``index`` of the file and its pose T_device_camera (4x4)."""
    entry = doc["CameraCalibrations"][index]
    label = str(entry.get("Label", f"CameraCalibrations[{index}]"))
    try:
        name, params = entry["Projection"]["Name"], entry["Projection"]["Params"]
    except (KeyError, TypeError):
        raise InputError(path, f"camera {label!r}: field 'Projection': needs Name and Params") from None
    if name not in PROJECTION_MODELS:
        raise InputError(
            path,
            f"camera {label!r}: field 'Projection.Name': unsupported model {name!r} "
            f"(supported: {', '.join(PROJECTION_MODELS)})",
        )
    cfg = entry.get("ConfigData")
    if isinstance(cfg, dict):  # newer files state the sensor config per camera
        try:
            size = (int(cfg["ImageWidth"]), int(cfg["ImageHeight"]))
            angle, radius = float(cfg["MaxSolidAngle"]), cfg.get("ValidRadius")
        except (KeyError, TypeError, ValueError):
            raise InputError(
                path,
                f"camera {label!r}: field 'ConfigData': needs ImageWidth, ImageHeight, MaxSolidAngle",
            ) from None
    elif label in SENSOR_SPECS:
        size, radius, angle = SENSOR_SPECS[label]
    else:
        raise InputError(path, f"camera {label!r}: field 'ConfigData': missing, and not an Aria Gen1 label")
    size, radius = _image_size(doc, index, label, size, radius, path)
    return _make(label, PROJECTION_MODELS[name], params, size, angle, radius, path), _device_transform(
        entry, path, label
    )


def projectaria_available() -> bool:
    """Whether projectaria_tools (``pip install projectaria-tools``) can be imported."""
    try:
        import projectaria_tools.core.calibration  # noqa: F401
    except ImportError:
        return False
    return True


def _projectaria_cameras(
    doc: dict, indices: dict[str, int], subtype: str, path: Path
) -> tuple[dict[str, tuple[CameraModel, np.ndarray]], np.ndarray]:
    """The cameras ``indices`` names and T_device_cpf, as projectaria_tools reads them.

    projectaria's ``device_calibration_from_json_string`` parses the camera entries
    (projection, sensor config, T_Device_Camera) and knows the CAD CPF of the subtype. It is
    given the entries with the DeviceClassInfo and OriginSpecification the own parser
    assumes (online records carry neither), so both read the same device; the own parser
    checks the entries first, since projectaria accepts wrong parameter counts, unknown
    models and non-unit quaternions without a word. ``ImageSizes`` is applied as by
    :func:`_image_size` (projectaria's device parser ignores it).
    """
    from projectaria_tools.core import calibration

    minimal = {
        "DeviceClassInfo": {"DeviceClass": "Aria", "BuildVersion": subtype},
        "OriginSpecification": {"Type": "Custom", "ChildLabel": ORIGIN_LABEL},
        "CameraCalibrations": [doc["CameraCalibrations"][i] for i in indices.values()],
    }
    device = calibration.device_calibration_from_json_string(json.dumps(minimal))
    if device is None:
        raise InputError(path, "projectaria_tools could not read the calibration")
    cameras = {}
    for label, index in indices.items():
        pa = device.get_camera_calib(label)
        radius = pa.get_valid_radius()
        size, radius = _image_size(doc, index, label, tuple(int(v) for v in pa.get_image_size()), radius, path)
        model = PROJECTARIA_MODELS[pa.get_model_name().name]
        camera = _make(
            label, model, [float(v) for v in pa.get_projection_params()], size, pa.get_max_solid_angle(), radius, path
        )
        cameras[label] = (camera, pa.get_transform_device_camera().to_matrix())
    # the CAD CPF is given relative to the origin camera (the device frame in CAD)
    return cameras, cameras[ORIGIN_LABEL][1] @ device.get_transform_device_cpf().to_matrix()


def rig_from_aria_calibration(
    path: str | Path,
    cameras: Sequence[str] = DEFAULT_CAMERAS,
    subtype: str | None = None,
    record: int = 0,
    name: str | None = None,
    parser: str = "auto",
) -> Rig:
    """A rig with the given cameras of an Aria calibration file, headset frame = CPF.

    ``subtype`` (DVT-S or DVT-L) overrides DeviceClassInfo.BuildVersion; online
    calibrations carry none, and DVT-S is assumed (the CPF of the two differs by
    about 2 mm). The mount puts the CPF at the eyes (:data:`EYES_IN_HEAD_M`).
    ``parser``: ``projectaria`` (projectaria_tools reads the cameras and the CAD CPF),
    ``own`` (this module's reader and :data:`CAD_T_SLAMLEFT_CPF`) or ``auto`` (projectaria
    where it is installed); both give the same rig (tests/simxr_data/rig/test_rigs.py).
    """
    path = Path(path)
    return rig_from_calibration_doc(
        read_calibration_record(path, record),
        path,
        cameras,
        subtype,
        name,
        f"{path.name} (record {record}) by simxr-data rig import-aria",
        parser,
    )


def rig_from_calibration_doc(
    doc: dict[str, Any],
    path: str | Path,
    cameras: Sequence[str] = DEFAULT_CAMERAS,
    subtype: str | None = None,
    name: str | None = None,
    origin_text: str | None = None,
    parser: str = "auto",
) -> Rig:
    """As :func:`rig_from_aria_calibration`, from a parsed calibration dict (e.g. the
    ``calib_json`` tag of a VRS file); ``path`` names the source in errors, ``origin_text``
    in the rig's ``source`` text."""
    path = Path(path)
    if parser not in PARSERS:
        raise InputError(None, f"parser {parser!r}: expected one of {', '.join(PARSERS)}")
    if parser == "projectaria" and not projectaria_available():
        raise InputError(
            None, "parser 'projectaria': projectaria_tools is not installed (pip install projectaria-tools)"
        )
    info = doc.get("DeviceClassInfo") or {}
    if info.get("DeviceClass", "Aria") != "Aria":
        raise InputError(
            path,
            f"field 'DeviceClassInfo.DeviceClass': {info['DeviceClass']!r} "
            "is not Aria Gen1 (the only device whose CPF is known here)",
        )
    subtype_from = "given" if subtype else ("from the file" if info.get("BuildVersion") else "assumed")
    subtype = subtype or info.get("BuildVersion") or DEFAULT_SUBTYPE
    if subtype not in CAD_T_SLAMLEFT_CPF:
        raise InputError(
            path,
            f"device subtype {subtype!r} has no known CPF (known: {', '.join(CAD_T_SLAMLEFT_CPF)}); pass --subtype",
        )
    origin = (doc.get("OriginSpecification") or {}).get("ChildLabel", ORIGIN_LABEL)
    if origin != ORIGIN_LABEL:
        raise InputError(path, f"field 'OriginSpecification.ChildLabel': {origin!r}, expected {ORIGIN_LABEL!r}")
    parsed, indices = {}, {}
    for i in range(len(doc["CameraCalibrations"])):
        entry = doc["CameraCalibrations"][i]
        label = str(entry.get("Label", "")) if isinstance(entry, dict) else ""
        if label in cameras or label == ORIGIN_LABEL:
            parsed[label], indices[label] = _camera(doc, i, path), i  # the own reader checks every entry
    missing = [c for c in (*cameras, ORIGIN_LABEL) if c not in parsed]
    if missing:
        have = [str(c.get("Label")) for c in doc["CameraCalibrations"] if isinstance(c, dict)]
        raise InputError(path, f"camera {missing[0]!r}: not in the file (cameras: {', '.join(have)})")
    if parser == "projectaria" or (parser == "auto" and projectaria_available()):
        parsed, T_device_cpf = _projectaria_cameras(doc, indices, subtype, path)
    else:
        T_device_cpf = parsed[ORIGIN_LABEL][1] @ make_transform(*CAD_T_SLAMLEFT_CPF[subtype])
    T_cpf_device = invert(T_device_cpf)
    rig_cameras = tuple(RigCamera(label, parsed[label][0], T_cpf_device @ parsed[label][1]) for label in cameras)
    serial = str(doc.get("Serial") or "unknown")
    serials = ", ".join(
        f"{c.get('Label')} {c.get('SerialNumber')}"
        for c in doc["CameraCalibrations"]
        if isinstance(c, dict) and c.get("Label") in cameras
    )
    kind = str(doc.get("CalibrationSource") or ("online" if "tracking_timestamp_us" in doc else "unknown"))
    rig = Rig(
        name=name or f"aria-{serial}",
        cameras=rig_cameras,
        T_head_headset=make_transform(EYES_IN_HEAD_M, Q_HEAD_HEADSET_LEVEL),
        description=(
            f"Project Aria glasses (Gen1, {subtype}), device serial {serial}: "
            f"{', '.join(cameras)} with the exact parameters of its {kind} calibration."
        ),
        source=(
            f"Imported from {origin_text or path.name}. "
            f"Headset frame = CPF, T_device_cpf from Aria Gen1 CAD extrinsics for {subtype} "
            f"(subtype {subtype_from}), as projectaria_tools defines it. "
            f"Camera serials: {serials}. Mount: CPF at the eyes of the default body, "
            f"{list(EYES_IN_HEAD_M)} m in the Head frame."
        ),
    )
    check_camera_sees_body(rig, path)
    return rig
