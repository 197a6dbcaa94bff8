"""A rendered dataset bound to the simulator: what the headset measures, and the reference.

:class:`SensorStream` opens a dataset written by ``simxr-data render`` (or
``simxr-data adt-shards``) and gives, per sequence:

* the **sensor readings** a method may see (:class:`SequenceSensors`): the
  camera images, the headset pose and its velocity (finite differences at the
  sequence's rate), the headset's mount on the body, and the labels that
  evaluation needs (in-frame and visible joints);
* the **reference motion** the simulator follows and the teacher imitates
  (:meth:`SensorStream.reference`): rebuilt from the shard's own ground truth
  (local joint rotations, root translation, the label skeleton, the mount), so
  the reference and the images describe the same motion. No clean-up is
  applied (no floor levelling, no lift out of the floor): the reference
  headset equals the recorded headset pose at every frame, up to rounding.

:meth:`SensorStream.observe` assembles a batched
:class:`~simxr_bench.policies.base.Observation` for environments at frames
``t``: the images and headset reading of frame t+1 (the incoming frame, as
SimXR looks images up by the reference clock, nearest frame) and the simulated
state. Sequences are read whole with random access into the shards and kept
in an LRU cache of ``cache_bytes``.

**Protocols.** ``protocol="synthetic"`` (the default, what training uses) gives
the above. ``protocol="real"`` applies SimXR's real-data protocol
(:mod:`simxr_bench.sim.real_protocol`), as evaluation on real recordings (ADT)
does: the headset poses and the ground-truth joints (kept for scoring only) are
shifted up by one constant per sequence so frame 0's implied head stands at the
mean body's standing head height; the reference is the mean body's standing pose
under the headset at every frame (not the fitted body), with the real headset as
its ``headset``; the body weight is the mean body's. ``protocol="auto"`` picks
"real" for datasets written by ``simxr-data adt-shards`` and "synthetic" for
renders. :meth:`SensorStream.identity` names both the dataset's ``source``
("render" | "adt", from its dataset.json) and the ``protocol``.

Aria images are turned upright (``upright``, default: for rigs named ``aria*``),
as ADT stores them and SimXR's Aria student sees them; other rigs' images are
given as stored (Quest's landscape 160x120, as SimXR's Quest student sees them).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from simxr_data.dataset import Dataset
from simxr_data.errors import InputError
from simxr_data.feasibility import check_feasibility
from simxr_data.rig import upright_turns
from simxr_data.skeleton import Skeleton

from .policies.base import Observation
from .sim.humanoid import humanoid_for
from .sim.real_protocol import (
    MEAN_SKELETON,
    PROTOCOLS,
    height_shift,
    reference_under_headset,
    shift_up,
)
from .sim.reference import ReferenceMotion
from .sim.spec import CONTROL_HZ
from .sim.state import SimState


@dataclass(frozen=True, eq=False)
class SequenceSensors:
    """One sequence's headset readings and labels (frames T, cameras V)."""

    name: str
    images: np.ndarray  # [T, V, h, w] uint8, upright
    headset_pose: np.ndarray  # [T, 4, 4] T_world_headset
    headset_velocity: np.ndarray  # [T, 6] linear (m/s), angular (rad/s), world; frame t: from t-1 to t
    T_head_headset: np.ndarray  # [4, 4]
    joints: np.ndarray  # [T, 24, 3] ground-truth joints (m), for evaluation only
    in_frame: np.ndarray  # [T, V, 24] bool
    visible: np.ndarray  # [T, V, 24] bool
    height_shift: float = 0.0  # m added to the recorded heights (real-data protocol; 0: as recorded)

    @property
    def num_frames(self) -> int:
        return int(self.headset_pose.shape[0])

    @property
    def nbytes(self) -> int:
        return int(self.images.nbytes + self.joints.nbytes + self.headset_pose.nbytes)


def headset_velocity(poses: np.ndarray, fps: float) -> np.ndarray:
    """[T, 6] finite-difference velocity of poses [T, 4, 4]: frame t from t-1 to t
    (frame 0 repeats frame 1's); angular velocity in world axes (rad/s)."""
    if poses.shape[0] < 2:
        return np.zeros((poses.shape[0], 6))
    lin = np.diff(poses[:, :3, 3], axis=0) * fps
    rel = poses[1:, :3, :3] @ np.swapaxes(poses[:-1, :3, :3], -1, -2)  # R_t R_{t-1}^T, world axes
    ang = Rotation.from_matrix(rel).as_rotvec() * fps
    vel = np.concatenate([lin, ang], axis=-1)
    return np.concatenate([vel[:1], vel], axis=0)


def reference_rate(fps: float) -> float:
    """The rate a reference is built at: the control rate for a recording within 1 % of it
    (real cameras: ADT's SLAM captures run at a nominal 30 Hz, measured e.g. 30.005 Hz over
    a short clip; one frame per control step), else ``fps`` itself (which the simulator
    refuses with a one-line error)."""
    return CONTROL_HZ if abs(fps - CONTROL_HZ) <= 0.01 * CONTROL_HZ else fps


def sequence_feasibility(stream, names: list[str]) -> dict[str, bool]:
    """Whether each of a stream's sequences can be followed on a flat floor
    (:func:`simxr_data.feasibility.check_feasibility` of its ground-truth joints, the motion
    the humanoid follows; soles estimated from the feet's joints). ``stream`` needs
    ``sensors(name).joints`` and ``dataset.info(name)["fps"]``, as :class:`SensorStream`."""
    return {n: not check_feasibility(stream.sensors(n).joints, float(stream.dataset.info(n)["fps"])) for n in names}


class SensorStream:
    """A dataset's sequences as sensor readings and references (module doc)."""

    def __init__(
        self, root: str | Path, cache_bytes: int = 2 << 30, upright: bool | None = None, protocol: str = "synthetic"
    ):
        self.root = Path(root)
        self.dataset = Dataset(self.root)
        self.meta = self.dataset.meta
        self.cameras = self.dataset.cameras
        self.rig_name = str(self.meta.get("rig", {}).get("name", "unknown"))
        self.source = "adt" if self.meta.get("source") == "adt" else "render"
        if protocol == "auto":
            protocol = "real" if self.source == "adt" else "synthetic"
        if protocol not in PROTOCOLS:
            raise ValueError(f"unknown protocol {protocol!r}; choose one of {', '.join(PROTOCOLS)} or auto")
        self.protocol = protocol
        self.cache_bytes = int(cache_bytes)
        self._sensors: OrderedDict[str, SequenceSensors] = OrderedDict()
        self._refs: dict[str, ReferenceMotion] = {}
        self._motion: dict[str, dict[str, np.ndarray]] = {}  # root translation, local rotations (privileged)
        self._weights: dict[str, float] = {}
        self._feasible: dict[str, bool] = {}
        self._turns: tuple[int, ...] | None = None
        self.upright = self.rig_name.lower().startswith("aria") if upright is None else bool(upright)

    # ------------------------------------------------------------ identity
    def identity(self) -> dict:
        """What a checkpoint or an evaluation records of the data: folder, rig, cameras,
        configuration hash, counts, ``source`` ("render": ``simxr-data render``; "adt":
        ``simxr-data adt-shards``) and ``protocol`` ("synthetic" | "real")."""
        return {
            "root": str(self.root.resolve()),
            "rig": self.rig_name,
            "cameras": list(self.cameras),
            "config_hash": self.meta.get("config_hash"),
            "sequences": len(self.dataset),
            "frames": self.meta.get("frames"),
            "source": self.source,
            "protocol": self.protocol,
        }

    def split(self, name: str, feasible_only: bool = False) -> list[str]:
        """Sequence ids of ``name`` ("train", "test" or "all"); with ``feasible_only``
        those a humanoid can follow on a flat floor (:meth:`feasibility`)."""
        ids = sorted(self.dataset.sequence_ids if name == "all" else self.dataset.split(name))
        if feasible_only:
            fine = self.feasibility(ids)
            ids = [n for n in ids if fine[n]]
        return ids

    def require_split(self, name: str, feasible_only: bool = False) -> list[str]:
        """:meth:`split`, or :class:`InputError` saying why it is empty."""
        ids = self.split(name, feasible_only)
        if not ids:
            why = " that a humanoid can follow on a flat floor (drop --feasible-only)" if feasible_only else ""
            raise InputError(self.root, f"has no sequences in the {name!r} split{why}")
        return ids

    def feasibility(self, names: list[str]) -> dict[str, bool]:
        """Whether each sequence can be followed on a flat floor (:func:`sequence_feasibility`;
        computed once per sequence)."""
        self._feasible.update(sequence_feasibility(self, [n for n in names if n not in self._feasible]))
        return {n: self._feasible[n] for n in names}

    @property
    def image_shape(self) -> tuple[int, int, int]:
        """(V, h, w) of the images a method sees (upright)."""
        return self.sensors(self.split("all")[0]).images.shape[1:]

    def frames(self, sequence: str) -> int:
        return self.dataset.frames(sequence)

    # ------------------------------------------------------------ readings
    def turns(self) -> tuple[int, ...]:
        if self._turns is None and not self.upright:
            self._turns = (0,) * len(self.cameras)
        if self._turns is None:
            info = self.dataset.info(self.split("all")[0])
            self._turns = tuple(upright_turns(np.asarray(info["cameras"][c]["T_headset_camera"])) for c in self.cameras)
        return self._turns

    def sensors(self, sequence: str) -> SequenceSensors:
        """The sequence's readings (read once, then cached)."""
        if sequence in self._sensors:
            self._sensors.move_to_end(sequence)
            return self._sensors[sequence]
        data = self.dataset.sequence(sequence)
        info = self.dataset.info(sequence)
        images = data["images"]
        turns = self.turns()
        if any(turns):
            images = np.stack([np.rot90(images[:, v], -k, axes=(1, 2)) for v, k in enumerate(turns)], axis=1)
        poses = data["headset_pose"]
        if not np.isfinite(poses).all():
            raise InputError(self.root, f"{sequence}: headset poses hold NaN or infinite values")
        mount = np.asarray(info["T_head_headset"], dtype=np.float64)
        joints, dz = data["joints"], 0.0
        if self.protocol == "real":
            dz = height_shift(poses, mount, MEAN_SKELETON)
            poses = shift_up(poses, dz)
            joints = np.array(joints, dtype=np.float64, copy=True)
            joints[..., 2] += dz
        item = SequenceSensors(
            sequence,
            np.ascontiguousarray(images),
            poses,
            headset_velocity(poses, float(info["fps"])),
            mount,
            joints,
            data["in_frame"],
            data["visible"],
            dz,
        )
        self._sensors[sequence] = item
        self._motion[sequence] = {"root_translation": data["root_translation"], "local_quats": data["local_quats"]}
        while len(self._sensors) > 1 and sum(s.nbytes for s in self._sensors.values()) > self.cache_bytes:
            self._sensors.popitem(last=False)
        return item

    def reference(self, sequence: str) -> ReferenceMotion:
        """The motion the simulator follows for ``sequence`` (module doc), built once."""
        if sequence not in self._refs and self.protocol == "real":
            s = self.sensors(sequence)
            fps = reference_rate(float(self.dataset.info(sequence)["fps"]))
            self._refs[sequence] = reference_under_headset(
                s.headset_pose, s.T_head_headset, sequence, MEAN_SKELETON, fps
            )
        if sequence not in self._refs:
            info = self.dataset.info(sequence)
            if sequence not in self._motion:
                self.sensors(sequence)
            gt = self._motion[sequence]
            skeleton = Skeleton(np.asarray(info["skeleton_offsets"], dtype=np.float64))
            self._refs[sequence] = ReferenceMotion.from_arrays(
                gt["root_translation"],
                gt["local_quats"],
                reference_rate(float(info["fps"])),
                skeleton,
                sequence,
                np.asarray(info["T_head_headset"], dtype=np.float64),
                humanoid_for(skeleton),
                clear_floor=False,
            )
        return self._refs[sequence]

    def body_weight(self, sequence: str) -> float:
        """m g (N) of the humanoid built on the sequence's skeleton (the mean body's under the
        real-data protocol)."""
        if sequence not in self._weights:
            info = self.dataset.info(sequence)
            skeleton = (
                MEAN_SKELETON if self.protocol == "real" else Skeleton(np.asarray(info["skeleton_offsets"], np.float64))
            )
            self._weights[sequence] = humanoid_for(skeleton).weight
        return self._weights[sequence]

    # ------------------------------------------------------------ observations
    def observe(
        self, sequences: list[str], frames: np.ndarray, state: SimState, with_images: bool = True
    ) -> Observation:
        """The batched observation of environments following ``sequences`` at ``frames``
        (their simulated ``state``): readings of frame t+1 (the last frame where the
        sequence ends)."""
        imgs, poses, vels, mounts, weights = [], [], [], [], []
        for name, t in zip(sequences, np.asarray(frames).tolist()):
            s = self.sensors(name)
            k = min(int(t) + 1, s.num_frames - 1)
            if with_images:
                imgs.append(s.images[k])
            poses.append(s.headset_pose[k])
            vels.append(s.headset_velocity[k])
            mounts.append(s.T_head_headset)
            weights.append(self.body_weight(name))
        return Observation(
            np.stack(imgs) if with_images else None,
            np.stack(poses),
            np.stack(vels),
            np.stack(mounts),
            np.asarray(weights),
            state,
        )
