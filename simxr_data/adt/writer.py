"""Write SMPL-24 motion as an ADT-format sequence folder (for tests and tools).

Produces ``Skeleton_<name>.json`` (51 joints via the documented
correspondence, scene frame Y up), ``aria_trajectory.csv`` (the device worn at
the head through a rig's mount), ``skeleton_aria_association.json`` and
``metadata.json``: enough for :func:`simxr_data.adt.reader.read_sequence`.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..motion import MotionClip
from ..skeleton import JOINT_INDEX
from .correspondence import adt_points
from .reader import ADT_TO_WORLD, GRAVITY_COLUMNS, POSE_COLUMNS

SKELETON_RATE_HZ = 120.0


def write_adt_folder(
    folder: str | Path,
    clip: MotionClip,
    T_head_device: np.ndarray,
    serial: str = "SYNTH0001",
    noise_m: float = 0.0,
    seed: int = 0,
    start_ns: int = 1_000_000_000,
    skeleton_name: str = "Skeleton_S",
) -> Path:
    """Write ``clip`` (resampled to 120 Hz skeleton frames, device poses at 30 Hz)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fine = clip.resample(SKELETON_RATE_HZ)
    pos, rot = fine.global_transforms()
    joints = adt_points(pos, rot)
    if noise_m:
        joints = joints + np.random.default_rng(seed).normal(0.0, noise_m / np.sqrt(3), joints.shape)
    t_ns = start_ns + np.round(np.arange(fine.num_frames) / SKELETON_RATE_HZ * 1e9).astype(np.int64)
    scene = joints @ ADT_TO_WORLD  # world -> scene (inverse of the reader's map)
    frames = [{"joints": f.tolist(), "markers": [], "timestamp_ns": int(t)} for f, t in zip(scene, t_ns)]
    (folder / f"{skeleton_name}.json").write_text(
        json.dumps({"dt_optitrack_minus_device_ns": {serial: 0}, "frames": frames})
    )
    (folder / "skeleton_aria_association.json").write_text(
        json.dumps(
            {"SkeletonMetadata": [{"AssociatedDeviceSerial": serial, "SkeletonId": 1, "SkeletonName": skeleton_name}]}
        )
    )
    (folder / "metadata.json").write_text(json.dumps({"serial": serial, "scene": "synthetic", "num_skeletons": 1}))

    cpos, crot = clip.global_transforms()
    head = JOINT_INDEX["Head"]
    T_world_head = np.tile(np.eye(4), (clip.num_frames, 1, 1))
    T_world_head[:, :3, :3], T_world_head[:, :3, 3] = crot[:, head], cpos[:, head]
    T = T_world_head @ T_head_device
    rot_scene = ADT_TO_WORLD.T @ T[:, :3, :3]
    quat = Rotation.from_matrix(rot_scene).as_quat()
    trans = T[:, :3, 3] @ ADT_TO_WORLD
    t_us = (start_ns + np.round(np.arange(clip.num_frames) / clip.fps * 1e9)) // 1000
    with open(folder / "aria_trajectory.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            ["graph_uid", "tracking_timestamp_us", "utc_timestamp_ns", *POSE_COLUMNS, *GRAVITY_COLUMNS, "quality_score"]
        )
        for t, p, q in zip(t_us, trans, quat):
            w.writerow(["synthetic", int(t), -1, *p, *q, 0, -9.81, 0, 1.0])
    return folder
