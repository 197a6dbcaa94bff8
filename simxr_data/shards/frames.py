"""One rendered frame (or a sequence's header) as shard messages (see :mod:`.messages`)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..body.posing import PosedBody
from ..randomize.sampler import Randomization
from ..render.pipeline import CameraFrame
from ..render.timing import StageTimer
from .messages import (
    HEADSET,
    WORLD,
    annotations_message,
    calibration_message,
    camera_topic,
    depth_message,
    image_message,
    joints_message,
    pose_message,
    transforms_message,
)
from .writer import ShardWriter

# zlib's run-length strategy: sensor noise leaves LZ77 nothing to match, while the black
# outside the fisheye circle and the masks are runs; on the default 160x120 images this is
# 35 % faster than level 3's default strategy and 9 % smaller (0.33 vs 0.51 ms, 11.3 vs 12.5 kB)
PNG_PARAMS = [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE]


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


def write_frame(writer: ShardWriter, t_ns: int, frame: int, cameras: dict[str, CameraFrame],
                T_world_headset: np.ndarray, T_headset_cameras: dict[str, np.ndarray],
                posed: PosedBody, draw: Randomization, calibrations: dict[str, dict],
                masks: bool, depth: bool, timer: StageTimer) -> None:  # fmt: skip
    """All messages of one rendered frame, at log time ``t_ns``; ``frame`` indexes ``posed``."""
    write_frame_messages(writer, t_ns, frame, cameras, T_world_headset, T_headset_cameras, BodyFrame.of(posed, frame),
                         draw.to_dict(), calibrations, masks, depth, timer)  # fmt: skip


def write_frame_messages(writer: ShardWriter, t_ns: int, frame: int, cameras: dict[str, CameraFrame],
                         T_world_headset: np.ndarray, T_headset_cameras: dict[str, np.ndarray],
                         body: BodyFrame, randomization: dict, calibrations: dict[str, dict],
                         masks: bool, depth: bool, timer: StageTimer) -> None:  # fmt: skip
    """All messages of one frame (rendered or real), at log time ``t_ns``; ``randomization``
    is what /randomization carries (the drawn values; for real data, where the frame came from)."""
    with timer.stage("encoding"):
        pngs = {c: encode_png(cf.image) for c, cf in cameras.items()}
        mask_pngs = {c: encode_png(cf.mask) for c, cf in cameras.items()} if masks else {}
    with timer.stage("writing"):
        for label, cf in cameras.items():
            writer.write_proto(camera_topic(label, "image"), image_message(t_ns, label, pngs[label]), t_ns)
            writer.write_proto(camera_topic(label, "calibration"),
                               calibration_message(t_ns, label, calibrations[label]), t_ns)  # fmt: skip
            lab = cf.labels
            writer.write_proto(camera_topic(label, "joints"),
                               annotations_message(t_ns, lab.uv, lab.in_frame, lab.visible), t_ns)  # fmt: skip
            if masks:
                writer.write_proto(camera_topic(label, "mask"), image_message(t_ns, label, mask_pngs[label]), t_ns)
            if depth:
                writer.write_proto(camera_topic(label, "depth"), depth_message(t_ns, label, cf.range), t_ns)
        writer.write_proto("/headset/pose", pose_message(t_ns, T_world_headset), t_ns)
        tf = [(WORLD, HEADSET, T_world_headset)] + [(HEADSET, c, T) for c, T in T_headset_cameras.items()]
        writer.write_proto("/tf", transforms_message(t_ns, tf), t_ns)
        writer.write_proto("/body/joints", joints_message(t_ns, body.joints, body.rotations), t_ns)
        writer.write_json("/body/state", {
            "frame": frame, "root_translation": body.root_translation,
            "local_quats_xyzw": body.local_quats, "joint_positions": body.joints,
        }, t_ns)  # fmt: skip
        writer.write_json("/visibility", {"frame": frame, "cameras": {
            c: {"uv": cf.labels.uv, "in_frame": cf.labels.in_frame, "visible": cf.labels.visible,
                "range": cf.labels.range} for c, cf in cameras.items()}}, t_ns)  # fmt: skip
        writer.write_json("/randomization", {"frame": frame, **randomization}, t_ns)
