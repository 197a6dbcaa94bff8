"""One test sequence's ground truth, read from the dataset an evaluation names.

The per-sequence plots need what the evaluation file does not hold: the
ground-truth joints, the recorded headset poses and the mount, the camera
images and models, and the reference motion. They are read from
``source.dataset.root`` through :class:`~simxr_bench.sensors.SensorStream`
(images upright for Aria rigs, as the methods see them). A dataset that is not
on this machine, or no longer the one evaluated (its ``config_hash`` changed),
gives a note instead (:func:`load_truth`), never an error.

Frames: world Z up, m; ``T_a_b`` maps b-frame points into frame a. Camera models
are the exact ones of the shard's ``/sequence`` message (stored image size and
orientation); :meth:`CameraView.project` turns the pixels into the upright image.
The stream is opened with the ``protocol`` the evaluation recorded in its dataset
identity (when it did), so the ground truth and the reference are the ones it scored
against.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from simxr_data.cameras import CameraModel, make_camera
from simxr_data.cameras.rotate import turn_pixels
from simxr_data.errors import InputError
from simxr_data.skeleton import JOINT_INDEX, Skeleton

from ..sensors import SensorStream
from ..sim.humanoid import humanoid_for
from .tables import Result

HEAD_BODY = JOINT_INDEX["Head"] + 1  # MuJoCo body k is joint k - 1


@dataclass(frozen=True, eq=False)
class CameraView:
    """One headset camera as the images were stored, and how the stream turned them."""

    label: str
    camera: CameraModel  # exact model of the stored image
    T_headset_camera: np.ndarray  # [4, 4]
    turns: int  # clockwise quarter turns from the stored to the upright image

    def project(self, points: np.ndarray, T_world_headset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels [N, 2] in the upright image of world points [N, 3] seen from the headset at
        ``T_world_headset`` [4, 4], and [N] whether each is in front of the camera
        (within the model's ray angle; it may still fall outside the image)."""
        T = T_world_headset @ self.T_headset_camera
        p = (np.asarray(points, np.float64) - T[:3, 3]) @ T[:3, :3]
        uv = np.asarray(self.camera.project(p), np.float64)
        angle = np.arctan2(np.linalg.norm(p[:, :2], axis=-1), p[:, 2])
        ok = (angle <= self.camera.max_ray_angle) & np.isfinite(uv).all(axis=-1)
        return turn_pixels(uv, self.camera.size, self.turns), ok


@dataclass(frozen=True, eq=False)
class SequenceTruth:
    """Ground truth of one sequence (frames T, cameras V)."""

    root: Path
    name: str
    fps: float
    joints: np.ndarray  # [T, 24, 3] world (m)
    headset_pose: np.ndarray  # [T, 4, 4] T_world_headset, recorded
    T_head_headset: np.ndarray  # [4, 4] the mount
    images: np.ndarray  # [T, V, h, w] uint8, upright
    cameras: tuple[CameraView, ...]
    reference_qpos: np.ndarray  # [T, 76] the reference motion the simulator followed
    skeleton: Skeleton  # the simulated humanoid's (the reference's)

    @property
    def num_frames(self) -> int:
        return int(self.joints.shape[0])

    def simulated_headset(self, qpos: np.ndarray) -> np.ndarray:
        """[n, 3] world positions (m) of the simulated headset: the simulated Head joint's
        pose (MuJoCo forward kinematics of ``qpos`` [n, 76]) composed with the mount."""
        model = humanoid_for(self.skeleton).model
        data = mujoco.MjData(model)
        out = np.zeros((len(qpos), 3))
        for t, q in enumerate(np.asarray(qpos, np.float64)):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            R = data.xmat[HEAD_BODY].reshape(3, 3)
            out[t] = data.xpos[HEAD_BODY] + R @ self.T_head_headset[:3, 3]
        return out

    def headset_distance(self, qpos: np.ndarray) -> np.ndarray:
        """[n] distance (m) of the simulated headset to the recorded one: SimXR's success
        measure (a fall: above 0.5 m)."""
        sim = self.simulated_headset(qpos)
        return np.linalg.norm(sim - self.headset_pose[: len(sim), :3, 3], axis=-1)


def load_truth(result: Result, name: str) -> tuple[SequenceTruth | None, str | None]:
    """(the truth of sequence ``name`` from ``result``'s dataset, None) or (None, a note
    saying why it cannot be read here)."""
    ident = result.data.get("source", {}).get("dataset", {})
    root = Path(str(ident.get("root", "")))
    if not ident.get("root") or not (root / "dataset.json").is_file():
        return None, f"dataset {root} (of {result.path}) is not on this machine"
    protocol = ident.get("protocol")  # how the evaluation read the data (real-data protocol: shifted heights)
    try:
        stream = SensorStream(root, **({"protocol": protocol} if protocol else {}))
        if ident.get("config_hash") and stream.meta.get("config_hash") != ident["config_hash"]:
            return None, (
                f"dataset {root} is not the one {result.path} evaluated (config_hash "
                f"{stream.meta.get('config_hash')} against {ident['config_hash']})"
            )
        if name not in stream.dataset.sequence_ids:
            return None, f"dataset {root} has no sequence {name}"
        sens = stream.sensors(name)
        info = stream.dataset.info(name)
        turns = stream.turns()
        cams = []
        for label, k in zip(stream.cameras, turns):
            c = info["cameras"][label]
            model = make_camera(c["model"], c["params"], c["image_size"], c.get("max_ray_angle"), c.get("valid_radius"))
            cams.append(CameraView(label, model, np.asarray(c["T_headset_camera"], np.float64), int(k)))
        ref = stream.reference(name)
    except (InputError, OSError, KeyError, ValueError) as exc:
        return None, f"dataset {root}: cannot read {name} ({exc})"
    return SequenceTruth(
        root,
        name,
        float(info["fps"]),
        sens.joints,
        sens.headset_pose,
        sens.T_head_headset,
        sens.images,
        tuple(cams),
        np.asarray(ref.qpos),
        ref.skeleton,
    ), None
