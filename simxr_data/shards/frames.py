"""One rendered frame (or a sequence's header) as shard messages (see :mod:`.messages`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from ..frame_records import CameraFrame
from ..timing import StageTimer
from .messages import (
    annotations_message,
    body_scene_message,
    calibration_message,
    camera_topic,
    depth_message,
    image_message,
    pose_messages,
)
from .writer import ShardWriter

if TYPE_CHECKING:  # the producers' types, named only: storage imports no producer (docs/ARCHITECTURE.md)
    from ..body.posing import PosedBody

# zlib's run-length strategy at level 1 and PNG's "average" filter on every row: sensor
# noise leaves LZ77 little to match, while the black outside the fisheye circle and the
# masks are runs; one fixed filter spares libpng trying all five per row. On 32 rendered
# default 160x120 images: 0.49 against 1.04 ms per image with adaptive filters, 11.6 kB
# either way (level 3's default strategy: slower and larger still).
PNG_PARAMS = [
    cv2.IMWRITE_PNG_COMPRESSION,
    1,
    cv2.IMWRITE_PNG_STRATEGY,
    cv2.IMWRITE_PNG_STRATEGY_RLE,
    cv2.IMWRITE_PNG_FILTER,
    cv2.IMWRITE_PNG_FILTER_AVG,
]


def encode_png(image: np.ndarray) -> bytes:
    """Lossless PNG bytes of a uint8 image (deterministic for the same pixels)."""
    ok, buf = cv2.imencode(".png", image, PNG_PARAMS)
    if not ok:  # pragma: no cover - cv2 fails only on invalid input
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()


def messages_per_frame(cameras: int, masks: bool, depth: bool) -> int:
    """How many messages one frame writes."""
    return cameras * (3 + int(masks) + int(depth)) + 6


@dataclass(frozen=True, eq=False)
class BodyFrame:
    """The ground-truth body of one frame (world frame, m): global joint positions
    [24, 3] and rotations [24, 3, 3], root translation [3], local rotations [24, 4] (x, y, z, w)."""

    joints: np.ndarray
    rotations: np.ndarray
    root_translation: np.ndarray
    local_quats: np.ndarray

    @classmethod
    def of(cls, posed: PosedBody, frame: int) -> BodyFrame:
        clip = posed.clip
        return cls(posed.joints[frame], posed.rotations[frame], clip.root_translation[frame], clip.local_quats[frame])


def write_frame_messages(
    writer: ShardWriter,
    t_ns: int,
    frame: int,
    cameras: dict[str, CameraFrame],
    T_world_headset: np.ndarray,
    T_headset_cameras: dict[str, np.ndarray],
    body: BodyFrame,
    randomization: Any,
    calibrations: dict[str, dict],
    masks: bool,
    depth: bool,
    timer: StageTimer,
) -> None:
    """All messages of one frame (rendered or real), at log time ``t_ns``; ``randomization``
    is what /randomization carries: the draw (a dataclass, written as its derived type) or,
    for real data, where the frame came from (a ``simxr.FrameSource`` dict; see
    :func:`~.project_messages.randomization_message`)."""
    with timer.stage("encoding"):
        pngs = {c: encode_png(cf.image) for c, cf in cameras.items()}
        mask_pngs = {c: encode_png(cf.mask) for c, cf in cameras.items()} if masks else {}
    with timer.stage("writing"):
        for label, cf in cameras.items():
            writer.write_proto(camera_topic(label, "image"), image_message(t_ns, label, pngs[label]), t_ns)
            writer.write_proto(
                camera_topic(label, "calibration"), calibration_message(t_ns, label, calibrations[label]), t_ns
            )
            lab = cf.labels
            writer.write_proto(
                camera_topic(label, "joints"), annotations_message(t_ns, lab.uv, lab.in_frame, lab.visible), t_ns
            )
            if masks:
                writer.write_proto(camera_topic(label, "mask"), image_message(t_ns, label, mask_pngs[label]), t_ns)
            if depth:
                writer.write_proto(camera_topic(label, "depth"), depth_message(t_ns, label, cf.range), t_ns)
        head, tf, joints = pose_messages(t_ns, T_world_headset, T_headset_cameras, body.joints, body.rotations)
        writer.write_proto("/headset/pose", head, t_ns)
        writer.write_proto("/tf", tf, t_ns)
        writer.write_proto("/body/joints", joints, t_ns)
        writer.write_proto("/body", body_scene_message(t_ns, body.joints), t_ns)
        writer.write_project("/body/state", body_state(frame, body), t_ns)
        writer.write_project("/visibility", visibility(frame, cameras), t_ns)
        writer.write_randomization(frame, randomization, t_ns)


def body_state(frame: int, body: BodyFrame) -> dict:
    """The /body/state payload as plain lists: root translation and joint positions (world
    frame, m), local joint rotations (quaternions x, y, z, w)."""
    return {
        "frame": frame,
        "root_translation": body.root_translation.tolist(),
        "local_quats_xyzw": body.local_quats.tolist(),
        "joint_positions": body.joints.tolist(),
    }


def visibility(frame: int, cameras: dict[str, CameraFrame]) -> dict:
    """The /visibility payload: per camera the joints' uv (output px), in_frame, visible,
    range (m from the camera centre) and visible_depth (the depth test; labels without
    that field give their ``visible``), as plain lists."""
    return {
        "frame": frame,
        "cameras": {
            c: {
                "uv": cf.labels.uv.tolist(),
                "in_frame": cf.labels.in_frame.tolist(),
                "visible": cf.labels.visible.tolist(),
                "range": cf.labels.range.tolist(),
                "visible_depth": getattr(cf.labels, "visible_depth", cf.labels.visible).tolist(),
            }
            for c, cf in cameras.items()
        },
    }
