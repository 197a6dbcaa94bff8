"""The project's own topics as protobuf: /sequence, /body/state, /visibility, /randomization.

The message types are the dataclasses below, turned into proto3 types by
:mod:`.protobuf_schema` (package ``simxr``; the ``.proto`` text of each is in
docs/dataset_format.md, or ``proto_text(SEQUENCE)`` etc.). A shard embeds each type's
FileDescriptorSet as its channel's schema (schema and message encoding ``protobuf``), as
it does Foxglove's, so any MCAP client (Foxglove, ``@mcap/support``, ``mcap_protobuf``)
decodes them.

======================  ======================  ==========================================
topic                   message                 Python value (:func:`decode_project_message`)
======================  ======================  ==========================================
/sequence               simxr.Sequence          the producer's dict (see :func:`sequence_message`)
/body/state             simxr.BodyState         frame, root_translation [3], local_quats_xyzw
                                                [24][4], joint_positions [24][3]
/visibility             simxr.Visibility        frame, cameras {label: uv [24][2], in_frame,
                                                visible, visible_depth [24], range [24]}
/randomization          simxr.Randomization     frame and ``Randomization.to_dict()``
                                                (tuples as lists)
/randomization (real)   simxr.FrameSource       frame, source, device_time_ns, vrs_frame
======================  ======================  ==========================================

``simxr.Randomization`` is derived from the class of the draw it is given (the sampler's
``Randomization`` dataclass; storage imports no producer), so fields added there are
written without a change here; each shard carries the version it was written with and
readers decode with that (:func:`~.protobuf_schema.schema_type`). The fixed types
(Sequence, BodyState, Visibility, FrameSource) only ever gain fields.

Shards written before these types (JSON messages with a ``jsonschema`` schema) decode to
the same values: :func:`decode_project_message` looks at the channel's schema encoding.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any

import numpy as np
from google.protobuf.message import DecodeError

from ..frame_records import plain_fields
from .protobuf_schema import MessageType, derived_type, schema_type, to_python


# ------------------------------------------------------------------ geometry
@dataclass(frozen=True)
class Vector3:
    """A point or direction, x, y, z (m unless the field says otherwise)."""

    x: float
    y: float
    z: float


@dataclass(frozen=True)
class Quaternion:
    """A unit quaternion x, y, z, w (a rotation; its frames are the field's)."""

    x: float
    y: float
    z: float
    w: float


@dataclass(frozen=True)
class Point2:
    """A pixel position at the output image size: x along columns, y along rows (px, pixel
    centres at integers, docs/cameras.md)."""

    x: float
    y: float


@dataclass(frozen=True)
class Matrix4:
    """A 4x4 rigid transform T_a_b (maps frame-b points into frame a; translation in m).

    Attributes:
        row_major: the 16 entries row by row (T[0][0], T[0][1], ..., T[3][3]).
    """

    row_major: tuple[float, ...]


# ------------------------------------------------------------------ /body/state
@dataclass(frozen=True)
class BodyState:
    """/body/state: the ground-truth body of one frame; 24 SMPL joints in
    ``simxr_data.skeleton.JOINT_NAMES`` order.

    Attributes:
        frame: frame index in the sequence.
        root_translation: pelvis position, world frame (m).
        local_quats_xyzw: each joint's rotation relative to its parent (the pelvis': to the world).
        joint_positions: global joint positions, world frame (m).
    """

    frame: int
    root_translation: Vector3
    local_quats_xyzw: tuple[Quaternion, ...]
    joint_positions: tuple[Vector3, ...]


# ------------------------------------------------------------------ /visibility
@dataclass(frozen=True)
class CameraVisibility:
    """The 24 joints as one camera sees them (joint order of /body/state).

    Attributes:
        camera: the camera's label (as in /<camera>/image).
        uv: the joints' pixels, output size (px; outside the image where not in frame).
        in_frame: the camera model sees the joint (ray angle, image bounds, valid radius).
        visible: the dataset's visibility label (docs/dataset_format.md, Labels).
        range: distance from the camera centre to the joint (m).
        visible_depth: in frame and not hidden by the rendered surface (the depth test).
    """

    camera: str
    uv: tuple[Point2, ...]
    in_frame: tuple[bool, ...]
    visible: tuple[bool, ...]
    range: tuple[float, ...]
    visible_depth: tuple[bool, ...]


@dataclass(frozen=True)
class Visibility:
    """/visibility: per camera (rig order), what each joint's label is in one frame.

    Attributes:
        frame: frame index in the sequence.
        cameras: one entry per camera.
    """

    frame: int
    cameras: tuple[CameraVisibility, ...]


# ------------------------------------------------------------------ /sequence
@dataclass(frozen=True)
class ShapeValue:
    """One body shape parameter (a beta or an Anny phenotype).

    Attributes:
        name: parameter name (beta0..beta9, or the phenotype's).
        value: its value (unitless).
    """

    name: str
    value: float


@dataclass(frozen=True)
class BodyModel:
    """The body that was posed.

    Attributes:
        model: body model (anny, smpl, smpl24-fit, ...).
        shape: its shape parameters (empty: the model's default shape).
    """

    model: str
    shape: tuple[ShapeValue, ...]


@dataclass(frozen=True)
class SequenceCamera:
    """One camera of the rig, exact model at the stored image size (docs/cameras.md).

    Attributes:
        label: the camera's label (topics /<label>/...).
        model: camera model name (pinhole, kb4, fisheye624, fisheye62).
        params: the model's parameters, in its order (px and unitless).
        image_size: width, height (px).
        max_ray_angle: largest ray angle from the optical axis it sees (rad); unset: the model's limit.
        valid_radius: radius around the principal point of valid pixels (px); unset: none.
        T_headset_camera: the camera's pose on the headset (camera frame -> headset frame, m).
    """

    label: str
    model: str
    params: tuple[float, ...]
    image_size: tuple[int, ...]
    max_ray_angle: float | None
    valid_radius: float | None
    T_headset_camera: Matrix4


@dataclass(frozen=True)
class CameraTurns:
    """How one camera's images were turned upright.

    Attributes:
        camera: the camera's label.
        turns: clockwise quarter turns applied to the recorded images.
    """

    camera: str
    turns: int


@dataclass(frozen=True)
class MountSpread:
    """How rigidly the recorded headset sat on the fitted head over a sequence.

    Attributes:
        m: spread of the measured mount's translation (m).
        deg: spread of its rotation (degrees).
    """

    m: float
    deg: float


@dataclass(frozen=True)
class FitError:
    """Residual of the skeleton fit over the core joints.

    Attributes:
        mean: mean joint error (mm).
        max: largest joint error (mm).
    """

    mean: float
    max: float


@dataclass(frozen=True)
class Sequence:
    """/sequence, once per sequence at its first frame's time: where it comes from, its
    body and skeleton, and the exact cameras. The fields after ``cameras`` are written for
    real recordings (adt-shards) only.

    Attributes:
        sequence: sequence id.
        index: the sequence's number in the dataset (its log times start at index x 1000 s).
        motion_id: the motion (library id, built-in activity, ADT sequence name).
        activity: activity label.
        split: train or test.
        seed: the dataset's seed.
        frame_start: first frame taken from the motion (real data: first VRS frame).
        frames: number of frames.
        fps: frame rate (Hz).
        skeleton_offsets: the label skeleton's rest offsets, each joint in its parent's frame (m).
        joint_names: the 24 joint names.
        body: the body model and shape.
        root_scale: scale applied to the motion's root translation.
        T_head_headset: the headset mount as used on this body (headset frame -> Head joint frame).
        render_size: width, height rendered (px).
        output_size: width, height stored (px).
        cameras: the rig's cameras, exact models at the output size.
        T_head_headset_measured: the mean recorded headset pose in the fitted Head joint frame.
        mount_spread: how much the recorded mount moved over the sequence.
        image_quarter_turns: per camera, the quarter turns that made the images upright.
        source: where the data comes from (adt).
        adt_sequence: the ADT sequence name.
        device_serial: the recording device's serial.
        skeleton: the ADT skeleton's name.
        vrs_frames: each frame's index in video.vrs.
        device_time_ns: each frame's device capture time (ns).
        visibility: how visible was labelled (depth: depth renders; in_frame: visible = in_frame).
        fit_error_mm: residual of the skeleton fit.
    """

    sequence: str
    index: int
    motion_id: str
    activity: str
    split: str
    seed: int
    frame_start: int
    frames: int
    fps: float
    skeleton_offsets: tuple[Vector3, ...]
    joint_names: tuple[str, ...]
    body: BodyModel
    root_scale: float
    T_head_headset: Matrix4
    render_size: tuple[int, ...]
    output_size: tuple[int, ...]
    cameras: tuple[SequenceCamera, ...]
    T_head_headset_measured: Matrix4 | None
    mount_spread: MountSpread | None
    image_quarter_turns: tuple[CameraTurns, ...]
    source: str | None
    adt_sequence: str | None
    device_serial: str | None
    skeleton: str | None
    vrs_frames: tuple[int, ...]
    device_time_ns: tuple[int, ...]
    visibility: str | None
    fit_error_mm: FitError | None


# ------------------------------------------------------------------ /randomization (real data)
@dataclass(frozen=True)
class FrameSource:
    """/randomization of real recordings: nothing was drawn; where the frame came from.

    Attributes:
        frame: frame index in the sequence.
        source: the data set (adt).
        device_time_ns: the capture's device time (ns).
        vrs_frame: the capture's index in video.vrs.
    """

    source: str
    device_time_ns: int
    vrs_frame: int


RECORD_FRAME = (("frame", int),)  # the leading field of /randomization messages: frame index in the sequence
SEQUENCE = derived_type(Sequence)
BODY_STATE = derived_type(BodyState)
VISIBILITY = derived_type(Visibility)
FRAME_SOURCE = derived_type(FrameSource, RECORD_FRAME)
FIXED_TYPES: dict[str, MessageType] = {t.name: t for t in (SEQUENCE, BODY_STATE, VISIBILITY, FRAME_SOURCE)}
PROJECT_TOPICS = {
    "/sequence": SEQUENCE.name,
    "/body/state": BODY_STATE.name,
    "/visibility": VISIBILITY.name,
    "/randomization": "simxr.Randomization",  # simxr.FrameSource for real recordings
}


def randomization_type(cls: type) -> MessageType:
    """``simxr.<cls name>`` for the dataclass of a draw, with the leading ``frame`` field."""
    return derived_type(cls, RECORD_FRAME)


# ------------------------------------------------------------------ writing
def _xyz(v: list[float]) -> dict[str, float]:
    x, y, z = v
    return {"x": x, "y": y, "z": z}


def _matrix(T: Any) -> dict[str, list[float]]:
    return {"row_major": np.asarray(T, dtype=np.float64).reshape(16).tolist()}


def _list(v: Any) -> list:
    return np.asarray(v).tolist() if isinstance(v, np.ndarray) else list(v)


def _scalar(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v


def _camera_fields(label: str, c: dict) -> dict:
    return {
        "label": label,
        "model": c["model"],
        "params": [float(p) for p in c["params"]],
        "image_size": [int(s) for s in c["image_size"]],
        "max_ray_angle": None if c.get("max_ray_angle") is None else float(c["max_ray_angle"]),
        "valid_radius": None if c.get("valid_radius") is None else float(c["valid_radius"]),
        "T_headset_camera": _matrix(c["T_headset_camera"]),
    }


_SEQUENCE_FIELDS: dict[str, Any] = {
    "skeleton_offsets": lambda v: [_xyz(p) for p in np.asarray(v, dtype=np.float64).tolist()],
    "joint_names": list,
    "body": lambda v: {"model": v["model"], "shape": [{"name": k, "value": float(x)} for k, x in v["shape"].items()]},
    "T_head_headset": _matrix,
    "T_head_headset_measured": _matrix,
    "render_size": _list,
    "output_size": _list,
    "cameras": lambda v: [_camera_fields(label, c) for label, c in v.items()],
    "mount_spread": lambda v: {k: float(x) for k, x in v.items()},
    "image_quarter_turns": lambda v: [{"camera": k, "turns": int(t)} for k, t in v.items()],
    "vrs_frames": _list,
    "device_time_ns": _list,
    "fit_error_mm": lambda v: {k: float(x) for k, x in v.items()},
}


def sequence_message(payload: dict[str, Any]) -> Any:
    """A simxr.Sequence from a producer's /sequence dict: the keys of :class:`Sequence`,
    matrices as 4x4 arrays, ``body`` as ``{"model", "shape": {name: value}}``, ``cameras``
    as ``{label: {model, params, image_size, max_ray_angle, valid_radius, T_headset_camera}}``,
    ``image_quarter_turns`` as ``{label: turns}``. A key the schema lacks raises ValueError."""
    fields = {k: _SEQUENCE_FIELDS.get(k, _scalar)(v) for k, v in payload.items()}
    return SEQUENCE.message_class(**fields)


def body_state_message(payload: dict[str, Any]) -> Any:
    """A simxr.BodyState from the /body/state dict (lists, as :func:`decode_project_message` gives)."""
    return BODY_STATE.message_class(
        frame=payload["frame"],
        root_translation=_xyz(payload["root_translation"]),
        local_quats_xyzw=[{"x": x, "y": y, "z": z, "w": w} for x, y, z, w in payload["local_quats_xyzw"]],
        joint_positions=[_xyz(p) for p in payload["joint_positions"]],
    )


def visibility_message(payload: dict[str, Any]) -> Any:
    """A simxr.Visibility from the /visibility dict (``cameras`` in rig order; each camera's
    ``visible_depth`` defaults to its ``visible``)."""
    return VISIBILITY.message_class(
        frame=payload["frame"],
        cameras=[
            {
                "camera": label,
                "uv": [{"x": u, "y": v} for u, v in c["uv"]],
                "in_frame": c["in_frame"],
                "visible": c["visible"],
                "range": c["range"],
                "visible_depth": c.get("visible_depth", c["visible"]),
            }
            for label, c in payload["cameras"].items()
        ],
    )


def randomization_message(frame: int, values: Any) -> Any:
    """The /randomization message of a frame: ``values`` is the draw (a dataclass instance,
    written as ``simxr.<its class>``) or, for real recordings, a :class:`FrameSource` dict."""
    if dataclasses.is_dataclass(values) and not isinstance(values, type):
        mt = randomization_type(type(values))
        return mt.message_class(frame=frame, **plain_fields(values))
    return FRAME_SOURCE.message_class(frame=frame, **values)


PROJECT_ENCODERS = {
    "/sequence": sequence_message,
    "/body/state": body_state_message,
    "/visibility": visibility_message,
}


# ------------------------------------------------------------------ reading
def _rows(values: list[float], n: int) -> list[list[float]]:
    return [values[i : i + n] for i in range(0, len(values), n)]


def _decode_body_state(data: bytes) -> dict[str, Any]:
    m = BODY_STATE.message_class.FromString(data)
    r = m.root_translation
    return {
        "frame": m.frame,
        "root_translation": [r.x, r.y, r.z],
        "local_quats_xyzw": [[q.x, q.y, q.z, q.w] for q in m.local_quats_xyzw],
        "joint_positions": [[p.x, p.y, p.z] for p in m.joint_positions],
    }


def _decode_visibility(data: bytes) -> dict[str, Any]:
    m = VISIBILITY.message_class.FromString(data)
    return {
        "frame": m.frame,
        "cameras": {
            c.camera: {
                "uv": [[p.x, p.y] for p in c.uv],
                "in_frame": list(c.in_frame),
                "visible": list(c.visible),
                "range": list(c.range),
                "visible_depth": list(c.visible_depth),
            }
            for c in m.cameras
        },
    }


def _camera_values(c: dict) -> tuple[str, dict]:
    c = dict(c)
    label = c.pop("label")
    c["T_headset_camera"] = _rows(c["T_headset_camera"]["row_major"], 4)
    return label, c


_SEQUENCE_VALUES: dict[str, Any] = {
    "skeleton_offsets": lambda v: [[p["x"], p["y"], p["z"]] for p in v],
    "body": lambda v: {"model": v["model"], "shape": {s["name"]: s["value"] for s in v["shape"]}},
    "T_head_headset": lambda v: _rows(v["row_major"], 4),
    "T_head_headset_measured": lambda v: _rows(v["row_major"], 4),
    "cameras": lambda v: dict(_camera_values(c) for c in v),
    "image_quarter_turns": lambda v: {t["camera"]: t["turns"] for t in v},
}


def _decode_sequence(data: bytes) -> dict[str, Any]:
    """The /sequence dict as its producer wrote it: fields a producer does not write (unset
    optional ones, empty repeated ones) are left out."""
    values = to_python(SEQUENCE.message_class.FromString(data), SEQUENCE.plan)
    return {k: _SEQUENCE_VALUES.get(k, lambda x: x)(v) for k, v in values.items() if v is not None and v != []}


_FIXED_DECODERS = {
    SEQUENCE.name: _decode_sequence,
    BODY_STATE.name: _decode_body_state,
    VISIBILITY.name: _decode_visibility,
}


def decode_project_message(schema: Any, data: bytes) -> dict[str, Any]:
    """The Python value of a message on a project topic (module doc), from its channel's
    ``schema`` (an MCAP schema record: ``name``, ``encoding``, ``data``). JSON messages of
    older shards (schema encoding ``jsonschema``) decode to the same values. Damaged data
    raises ValueError."""
    if schema.encoding == "jsonschema":
        return json.loads(data)
    if schema.encoding != "protobuf":
        raise ValueError(f"schema {schema.name}: unknown encoding {schema.encoding!r}")
    try:
        fixed = _FIXED_DECODERS.get(schema.name)
        if fixed is not None:
            return fixed(data)
        mt = schema_type(schema.name, schema.data)
        return to_python(mt.message_class.FromString(data), mt.plan)
    except DecodeError as exc:
        raise ValueError(f"{schema.name}: {exc}") from None
