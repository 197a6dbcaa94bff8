"""Topics of a shard and the messages on them: Foxglove's protobuf schemas and the project's.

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
/body                   foxglove.SceneUpdate        the skeleton in "world" (bones as lines,
                                                    joints as spheres) for the 3D panel
/body/state             simxr.BodyState             local rotations, root, joint positions
/visibility             simxr.Visibility            per camera: uv, in_frame, visible,
                                                    visible_depth, range
/randomization          simxr.Randomization         every drawn value of the frame
                        (real data: simxr.FrameSource, where the frame came from)
======================  ==========================  =================================

Once per sequence, at its first frame's time: ``/sequence`` (simxr.Sequence): ids,
split, seed, fps, skeleton offsets, body model and shape, the exact camera models and
poses on the headset. Every schema is protobuf (a FileDescriptorSet); the ``simxr``
types are defined in :mod:`.project_messages`, which also decodes them to plain values.
"""

from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.timestamp_pb2 import Timestamp

from ..rotations import rotmat_to_quat
from ..skeleton import PARENTS

WORLD = "world"
HEADSET = "headset"
SEQUENCE_SPACING_NS = 1000 * 10**9  # sequence k of a dataset starts at k * 1000 s

PROTOBUF_TOPICS = {
    "image": CompressedImage,
    "calibration": CameraCalibration,
    "joints": ImageAnnotations,
    "mask": CompressedImage,
    "depth": RawImage,
}
GLOBAL_PROTOBUF = {
    "/headset/pose": PoseInFrame,
    "/tf": FrameTransforms,
    "/body/joints": PosesInFrame,
    "/body": SceneUpdate,
}
BONE_THICKNESS_M, JOINT_DIAMETER_M = 0.025, 0.05
_BONES = [(parent, child) for child, parent in enumerate(PARENTS) if parent >= 0]
_BODY_COLOUR = {"r": 0.85, "g": 0.65, "b": 0.55, "a": 1.0}


def camera_topic(camera: str, kind: str) -> str:
    return f"/{camera}/{kind}"


def frame_time_ns(sequence_index: int, frame: int, fps: float) -> int:
    """Log time of ``frame`` of the dataset's sequence number ``sequence_index``."""
    return sequence_index * SEQUENCE_SPACING_NS + round(frame * 1e9 / fps)


def timestamp(t_ns: int) -> Timestamp:
    return Timestamp(seconds=t_ns // 10**9, nanos=t_ns % 10**9)


def pose_fields(translations: np.ndarray, quats: np.ndarray) -> list[dict]:
    """Fields of ``foxglove.Pose`` messages (as protobuf constructors take them) of
    translations [N, 3] (m) and quaternions [N, 4] (x, y, z, w).

    Plain dicts of Python floats: building the nested messages from them is several
    times faster than ``Vector3``/``Quaternion`` instances (which protobuf copies)."""
    return [
        {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}}
        for (x, y, z), (qx, qy, qz, qw) in zip(translations.tolist(), quats.tolist())
    ]


def image_message(t_ns: int, camera: str, png: bytes) -> CompressedImage:
    return CompressedImage(timestamp=timestamp(t_ns), frame_id=camera, data=png, format="png")


def depth_message(t_ns: int, camera: str, range_m: np.ndarray) -> RawImage:
    mm = np.clip(np.rint(range_m * 1000.0), 0, 65535).astype("<u2")
    return RawImage(
        timestamp=timestamp(t_ns),
        frame_id=camera,
        width=mm.shape[1],
        height=mm.shape[0],
        encoding="16UC1",
        step=2 * mm.shape[1],
        data=mm.tobytes(),
    )


def calibration_message(t_ns: int, camera: str, fields: dict) -> CameraCalibration:
    return CameraCalibration(timestamp=timestamp(t_ns), frame_id=camera, **fields)


def transforms_message(t_ns: int, transforms: list[tuple[str, str, dict]]) -> FrameTransforms:
    """``(parent, child, pose fields of T_parent_child)`` triples (see :func:`pose_fields`)
    as Foxglove frame transforms."""
    stamp = timestamp(t_ns)
    return FrameTransforms(
        transforms=[
            FrameTransform(
                timestamp=stamp,
                parent_frame_id=parent,
                child_frame_id=child,
                translation=p["position"],
                rotation=p["orientation"],
            )
            for parent, child, p in transforms
        ]
    )


def pose_message(t_ns: int, fields: dict, frame: str = WORLD) -> PoseInFrame:
    """One pose (its :func:`pose_fields`) in ``frame``."""
    return PoseInFrame(timestamp=timestamp(t_ns), frame_id=frame, pose=fields)


def joints_message(t_ns: int, poses: list[dict]) -> PosesInFrame:
    """The global joint poses (their :func:`pose_fields`, world frame) of one frame."""
    return PosesInFrame(timestamp=timestamp(t_ns), frame_id=WORLD, poses=poses)


def pose_messages(
    t_ns: int,
    T_world_headset: np.ndarray,
    T_headset_cameras: dict[str, np.ndarray],
    joint_positions: np.ndarray,
    joint_rotations: np.ndarray,
) -> tuple[PoseInFrame, FrameTransforms, PosesInFrame]:
    """/headset/pose, /tf (world->headset, headset-><camera>) and /body/joints of one frame,
    from the 4x4 transforms T_world_headset and T_headset_<camera> (m) and the joints'
    positions [N, 3] (m) and rotations [N, 3, 3] in the world frame. One batched quaternion
    conversion for all of them: scipy's cost is per call (~0.2-0.4 ms), hardly per matrix."""
    head_and_cameras = [T_world_headset, *T_headset_cameras.values()]
    translations = np.concatenate([np.stack([T[:3, 3] for T in head_and_cameras]), joint_positions])
    rotations = np.concatenate([np.stack([T[:3, :3] for T in head_and_cameras]), joint_rotations])
    poses = pose_fields(translations, rotmat_to_quat(rotations))
    head, cameras, joints = poses[0], poses[1 : len(head_and_cameras)], poses[len(head_and_cameras) :]
    tf = [(WORLD, HEADSET, head)] + [(HEADSET, c, p) for c, p in zip(T_headset_cameras, cameras)]
    return pose_message(t_ns, head), transforms_message(t_ns, tf), joints_message(t_ns, joints)


def body_scene_message(t_ns: int, joint_positions: np.ndarray) -> SceneUpdate:
    """/body: the skeleton of one frame (joint positions [24, 3], m, "world") as one scene entity
    ``body`` for Foxglove's 3D panel: the bones as a line list, the joints as spheres; each
    frame's entity replaces the last (same id)."""
    p = joint_positions.tolist()
    points = [{"x": x, "y": y, "z": z} for a, b in _BONES for x, y, z in (p[a], p[b])]
    identity = {"orientation": {"w": 1.0}}
    return SceneUpdate(
        entities=[
            {
                "timestamp": timestamp(t_ns),
                "frame_id": WORLD,
                "id": "body",
                "lines": [
                    {
                        "type": 2,  # LINE_LIST: pairs of points
                        "pose": identity,
                        "thickness": BONE_THICKNESS_M,
                        "color": _BODY_COLOUR,
                        "points": points,
                    }
                ],
                "spheres": [
                    {
                        "pose": {"position": {"x": x, "y": y, "z": z}, "orientation": {"w": 1.0}},
                        "size": {"x": JOINT_DIAMETER_M, "y": JOINT_DIAMETER_M, "z": JOINT_DIAMETER_M},
                        "color": _BODY_COLOUR,
                    }
                    for x, y, z in p
                ],
            }
        ]
    )


_GREEN = Color(r=0.1, g=0.9, b=0.2, a=1.0)
_ORANGE = Color(r=1.0, g=0.55, b=0.0, a=1.0)


def annotations_message(t_ns: int, uv: np.ndarray, in_frame: np.ndarray, visible: np.ndarray) -> ImageAnnotations:
    """Joints (uv [N, 2], output px) as points: green where visible, orange where in frame
    but occluded (a plain loop over the lists: cheaper than numpy masks for 24 joints)."""
    seen: list[dict] = []
    occluded: list[dict] = []
    for (u, v), inside, vis in zip(uv.tolist(), in_frame.tolist(), visible.tolist()):
        if vis:
            seen.append({"x": u, "y": v})
        elif inside:
            occluded.append({"x": u, "y": v})
    stamp = timestamp(t_ns)
    return ImageAnnotations(
        points=[
            PointsAnnotation(
                timestamp=stamp,
                type=PointsAnnotation.Type.POINTS,
                points=points,
                outline_color=colour,
                fill_color=colour,
                thickness=3.0,
            )
            for points, colour in ((seen, _GREEN), (occluded, _ORANGE))
            if points
        ]
    )


def sequence_cameras(rig) -> dict[str, dict]:
    """The exact camera models and poses of a rig (at the stored image size), as the
    /sequence message lists them."""
    return {
        c.label: {
            "model": c.camera.name,
            "params": list(c.camera.params),
            "image_size": list(c.camera.size),
            "max_ray_angle": c.camera.max_ray_angle,
            "valid_radius": c.camera.valid_radius,
            "T_headset_camera": np.asarray(c.T_headset_camera),
        }
        for c in rig.cameras
    }
