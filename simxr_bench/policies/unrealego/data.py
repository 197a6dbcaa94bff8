"""A rendered dataset's frames as UnrealEgo's samples: images, 2D joint labels, 3D joints.

UnrealEgo is single-frame: every frame of every sequence is one sample. Images
and pixel labels are turned upright exactly as
:class:`~simxr_bench.sensors.SensorStream` turns the images (Aria's sideways
cameras; Quest's as stored). The 3D targets are the ground-truth joints in the
headset frame (Aria CPF axes: x left, y up, z forward; metres):
``p_headset = T_world_headset^-1 p_world`` with the recorded headset pose.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simxr_data.cameras.rotate import turn_pixels
from simxr_data.errors import InputError

from ...sensors import SensorStream
from .config import UnrealEgoConfig


@dataclass(frozen=True, eq=False)
class FrameSet:
    """Frames of one or more sequences, stacked (N frames, V cameras)."""

    images: np.ndarray  # [N, V, h, w] uint8, upright
    uv: np.ndarray  # [N, V, 24, 2] float32 joint pixels of the upright images
    in_frame: np.ndarray  # [N, V, 24] bool
    joints: np.ndarray  # [N, 24, 3] float32, headset frame (m)
    sequence: np.ndarray  # [N] int: index into ``names``
    frame: np.ndarray  # [N] int: frame index in its sequence
    names: tuple[str, ...]

    def __len__(self) -> int:
        return int(self.images.shape[0])


def device_joints(joints_world: np.ndarray, T_world_headset: np.ndarray) -> np.ndarray:
    """World joints [..., J, 3] -> the headset frame of poses [..., 4, 4] (m)."""
    R, t = T_world_headset[..., :3, :3], T_world_headset[..., :3, 3]
    return np.einsum("...ji,...kj->...ki", R, joints_world - t[..., None, :])


def global_joints(joints_headset: np.ndarray, T_world_headset: np.ndarray) -> np.ndarray:
    """Headset-frame joints [..., J, 3] placed in the world with poses [..., 4, 4] (m)."""
    R, t = T_world_headset[..., :3, :3], T_world_headset[..., :3, 3]
    return np.einsum("...ij,...kj->...ki", R, joints_headset) + t[..., None, :]


def load_frames(stream: SensorStream, sequences: list[str], stride: int = 1) -> FrameSet:
    """Every ``stride``-th frame of ``sequences`` (module doc), read once from the shards."""
    turns = stream.turns()
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("images", "uv", "in_frame", "joints", "sequence", "frame")}
    for i, name in enumerate(sequences):
        data = stream.dataset.sequence(name)
        keep = np.arange(0, data["images"].shape[0], stride)
        images, uv = data["images"][keep], data["uv"][keep].astype(np.float64)
        h, w = images.shape[-2:]
        if any(turns):
            images = np.stack([np.rot90(images[:, v], -k, axes=(1, 2)) for v, k in enumerate(turns)], axis=1)
            uv = np.stack([turn_pixels(uv[:, v], (w, h), k) for v, k in enumerate(turns)], axis=1)
        parts["images"].append(np.ascontiguousarray(images))
        parts["uv"].append(uv.astype(np.float32))
        parts["in_frame"].append(np.asarray(data["in_frame"][keep], bool))
        parts["joints"].append(device_joints(data["joints"][keep], data["headset_pose"][keep]).astype(np.float32))
        parts["sequence"].append(np.full(keep.shape[0], i))
        parts["frame"].append(keep)
    stacked = {k: np.concatenate(v) for k, v in parts.items()}
    return FrameSet(names=tuple(sequences), **stacked)


def check_fits(config: UnrealEgoConfig, stream: SensorStream, where: str | Path) -> None:
    """InputError unless ``stream``'s images are the (V, h, w) ``config`` was built for."""
    views, h, w = stream.image_shape
    if (config.views, *config.image_size) != (views, h, w):
        raise InputError(
            where,
            f"expects {config.views} images of {config.image_size[1]}x{config.image_size[0]}; "
            f"{stream.root} has {views} of {w}x{h} (another rig or image size)",
        )
