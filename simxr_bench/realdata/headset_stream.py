"""A headset-only recording behind the sensor-stream interface the rollout reads.

:class:`HeadsetStream` holds one sequence: real headset poses (already in the rig's
headset frame, z-up world, e.g. from :func:`.mps.headset_trajectory`) with no
images and no body. It applies the real-data protocol (:mod:`.protocol`): the
poses are lifted so frame 0's implied head stands at the mean body's standing
head height, the reference is the mean body standing under the headset at every
frame (held by the evaluator only) and the body weight is the mean body's.
:meth:`observe` gives what a method may see, as
:meth:`~simxr_bench.sensors.SensorStream.observe` does: the headset reading of
frame t+1 and the simulated state, and no images (a method that reads images must
be run with its image input zeroed, :func:`.headset_eval.zero_vision`).
"""

from __future__ import annotations

import numpy as np

from ..policies.base import Observation
from ..sensors import headset_velocity
from ..sim.humanoid import humanoid_for
from ..sim.real_protocol import MEAN_SKELETON, height_shift, reference_under_headset, shift_up
from ..sim.reference import ReferenceMotion
from ..sim.state import SimState


class HeadsetStream:
    """One headset trajectory under the real-data protocol (module doc).

    ``T_world_headset`` [T, 4, 4] (m, z up, the rig's headset frame) at ``fps``;
    ``T_head_headset`` [4, 4] the rig's mount; ``name`` the sequence's name.
    """

    def __init__(
        self, T_world_headset: np.ndarray, T_head_headset: np.ndarray, fps: float = 30.0, name: str = "headset"
    ):
        poses = np.asarray(T_world_headset, dtype=np.float64)
        self.name = name
        self.fps = float(fps)
        self.T_head_headset = np.asarray(T_head_headset, dtype=np.float64)
        self.height_shift = height_shift(poses, self.T_head_headset, MEAN_SKELETON)
        self.headset_pose = shift_up(poses, self.height_shift)  # [T, 4, 4] what the method reads
        self.headset_velocity = headset_velocity(self.headset_pose, self.fps)  # [T, 6]
        self.weight = humanoid_for(MEAN_SKELETON).weight
        self._ref: ReferenceMotion | None = None

    @property
    def num_frames(self) -> int:
        return int(self.headset_pose.shape[0])

    def split(self, name: str = "all") -> list[str]:
        return [self.name]

    def reference(self, sequence: str) -> ReferenceMotion:
        """The evaluator's reference (module doc), built once."""
        self._known(sequence)
        if self._ref is None:
            self._ref = reference_under_headset(
                self.headset_pose, self.T_head_headset, self.name, MEAN_SKELETON, self.fps
            )
        return self._ref

    def body_weight(self, sequence: str) -> float:
        return self.weight

    def observe(
        self, sequences: list[str], frames: np.ndarray, state: SimState, with_images: bool = False
    ) -> Observation:
        """The batched observation at ``frames`` (the headset of frame t+1; no images)."""
        if with_images:
            raise ValueError("a headset trajectory has no images: zero the method's image input first")
        for s in sequences:
            self._known(s)
        k = np.minimum(np.asarray(frames, dtype=int) + 1, self.num_frames - 1)
        n = len(k)
        return Observation(
            None,
            self.headset_pose[k],
            self.headset_velocity[k],
            np.broadcast_to(self.T_head_headset, (n, 4, 4)).copy(),
            np.full(n, self.weight),
            state,
        )

    def _known(self, sequence: str) -> None:
        if sequence != self.name:
            raise KeyError(f"this headset stream holds {self.name!r}, not {sequence!r}")
