"""Topics of a shard and the messages on them (Foxglove protobuf schemas, JSON for the rest).

Per frame, at the frame's timestamp (see :func:`frame_time_ns`):

======================  ==========================  =================================
topic                   schema                      content
======================  ==========================  =================================
/<camera>/image         foxglove.CompressedImage    monochrome PNG (lossless)
/<camera>/calibration   foxglove.CameraCalibration  intrinsics (KB4 fit for Fisheye62/624)
/<camera>/joints        foxglove.ImageAnnotations   2D joints: green visible, orange in frame
/<camera>/mask          foxglove.CompressedImage    body mask PNG (255 = body; ``--masks``)
/<camera>/depth         foxglove.RawImage           range along the ray, 16UC1 mm (``--depth``)
/headset/pose           foxglove.PoseInFrame        headset pose in "world"
/tf                     foxglove.FrameTransforms    world->headset, headset-><camera>
/body/joints            foxglove.PosesInFrame       24 global joint poses in "world"
/body/state             simxr.BodyState (JSON)      local rotations, root, joint positions
/visibility             simxr.Visibility (JSON)     per camera: uv, in_frame, visible, range
/randomization          simxr.Randomization (JSON)  every drawn value of the frame
======================  ==========================  =================================

Once per sequence, at its first frame's time: ``/sequence`` (simxr.Sequence,
JSON): ids, split, seed, fps, skeleton offsets, body model and shape, the
exact camera models and poses on the headset.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.Point2_pb2 import Point2
from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from ..rotations import rotmat_to_quat

WORLD = "world"
HEADSET = "headset"
SEQUENCE_SPACING_NS = 1000 * 10**9  # sequence k of a dataset starts at k * 1000 s

PROTOBUF_TOPICS = {
    "image": CompressedImage, "calibration": CameraCalibration, "joints": ImageAnnotations,
    "mask": CompressedImage, "depth": RawImage,
}  # fmt: skip
GLOBAL_PROTOBUF = {"/headset/pose": PoseInFrame, "/tf": FrameTransforms, "/body/joints": PosesInFrame}
JSON_TOPICS = {"/body/state": "simxr.BodyState", "/visibility": "simxr.Visibility",
               "/randomization": "simxr.Randomization", "/sequence": "simxr.Sequence"}  # fmt: skip
JSON_SCHEMAS: dict[str, dict] = {
    "simxr.BodyState": {"type": "object", "properties": {
        "frame": {"type": "integer"}, "root_translation": {"type": "array"},
        "local_quats_xyzw": {"type": "array"}, "joint_positions": {"type": "array"}}},
    "simxr.Visibility": {"type": "object", "properties": {
        "frame": {"type": "integer"}, "cameras": {"type": "object"}}},
    "simxr.Randomization": {"type": "object"},
    "simxr.Sequence": {"type": "object"},
}  # fmt: skip


def camera_topic(camera: str, kind: str) -> str:
    return f"/{camera}/{kind}"


def frame_time_ns(sequence_index: int, frame: int, fps: float) -> int:
    """Log time of ``frame`` of the dataset's sequence number ``sequence_index``."""
    return sequence_index * SEQUENCE_SPACING_NS + round(frame * 1e9 / fps)


def timestamp(t_ns: int) -> Timestamp:
    return Timestamp(seconds=t_ns // 10**9, nanos=t_ns % 10**9)


def pose(T: np.ndarray, q: np.ndarray | None = None) -> Pose:
    """A Foxglove pose of a 4x4 transform (``q``: its quaternion x, y, z, w if known)."""
    q = rotmat_to_quat(T[:3, :3]) if q is None else q
    return Pose(position=Vector3(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))  # fmt: skip


def image_message(t_ns: int, camera: str, png: bytes) -> CompressedImage:
    return CompressedImage(timestamp=timestamp(t_ns), frame_id=camera, data=png, format="png")


def depth_message(t_ns: int, camera: str, range_m: np.ndarray) -> RawImage:
    mm = np.clip(np.rint(range_m * 1000.0), 0, 65535).astype("<u2")
    return RawImage(timestamp=timestamp(t_ns), frame_id=camera, width=mm.shape[1], height=mm.shape[0],
                    encoding="16UC1", step=2 * mm.shape[1], data=mm.tobytes())  # fmt: skip


def calibration_message(t_ns: int, camera: str, fields: dict) -> CameraCalibration:
    return CameraCalibration(timestamp=timestamp(t_ns), frame_id=camera, **fields)


def transforms_message(t_ns: int, transforms: list[tuple[str, str, np.ndarray]]) -> FrameTransforms:
    """``(parent, child, T_parent_child)`` triples as Foxglove frame transforms."""
    out = []
    quats = rotmat_to_quat(np.stack([T[:3, :3] for _, _, T in transforms]))
    for (parent, child, T), q in zip(transforms, quats):
        p = pose(T, q)
        out.append(FrameTransform(timestamp=timestamp(t_ns), parent_frame_id=parent, child_frame_id=child,
                                  translation=p.position, rotation=p.orientation))  # fmt: skip
    return FrameTransforms(transforms=out)


def pose_message(t_ns: int, T: np.ndarray, frame: str = WORLD) -> PoseInFrame:
    return PoseInFrame(timestamp=timestamp(t_ns), frame_id=frame, pose=pose(T))


def joints_message(t_ns: int, positions: np.ndarray, rotations: np.ndarray) -> PosesInFrame:
    T = np.broadcast_to(np.eye(4), (len(positions), 4, 4)).copy()
    T[:, :3, :3], T[:, :3, 3] = rotations, positions
    quats = rotmat_to_quat(rotations)
    return PosesInFrame(timestamp=timestamp(t_ns), frame_id=WORLD, poses=[pose(t, q) for t, q in zip(T, quats)])


_GREEN = Color(r=0.1, g=0.9, b=0.2, a=1.0)
_ORANGE = Color(r=1.0, g=0.55, b=0.0, a=1.0)


def annotations_message(t_ns: int, uv: np.ndarray, in_frame: np.ndarray, visible: np.ndarray) -> ImageAnnotations:
    """In-frame joints as points: green where visible, orange where occluded."""
    groups = []
    for sel, colour in ((visible, _GREEN), (in_frame & ~visible, _ORANGE)):
        if sel.any():
            pts = [Point2(x=float(u), y=float(v)) for u, v in uv[sel]]
            groups.append(PointsAnnotation(timestamp=timestamp(t_ns), type=PointsAnnotation.Type.POINTS,
                                           points=pts, outline_color=colour, fill_color=colour,
                                           thickness=3.0))  # fmt: skip
    return ImageAnnotations(points=groups)


def sequence_cameras(rig) -> dict[str, dict]:
    """The exact camera models and poses of a rig (at the stored image size), as the
    /sequence message lists them."""
    return {c.label: {"model": c.camera.name, "params": list(c.camera.params), "image_size": list(c.camera.size),
                      "max_ray_angle": c.camera.max_ray_angle, "valid_radius": c.camera.valid_radius,
                      "T_headset_camera": np.asarray(c.T_headset_camera)} for c in rig.cameras}  # fmt: skip


def json_bytes(payload: dict[str, Any]) -> bytes:
    """Compact, deterministic JSON (floats as Python writes them)."""
    return json.dumps(payload, separators=(",", ":"), sort_keys=True, default=_plain).encode("utf-8")


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
