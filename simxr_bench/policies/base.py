"""The interface every method implements: ``Policy.act(observation) -> Action``.

A method sees only what a worn headset and the avatar's own simulation give at
run time (:class:`Observation`): the camera images of the incoming frame, the
measured headset pose and velocity, how the headset sits on the avatar's head,
and the simulated body's own state (its proprioception). It never sees the
reference motion: that belongs to the privileged teachers
(:class:`~simxr_bench.teachers.base.Imitator`), which only the trainers and
evaluators hold.

Observations and actions may carry a leading batch axis (B environments
stepped together); ``Policy.act`` takes both forms.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from ..sim.state import HEAD, SimState
from ..teachers.base import Action


@dataclass(frozen=True)
class Observation:
    """What a method is given at one control step (world frame, Z up, metres, seconds).

    Attributes:
        images: [(B,) V, h, w] uint8 monochrome images of the incoming frame t+1,
            cameras in the dataset's order; None where no camera images exist.
        headset_pose: [(B,) 4, 4] measured T_world_headset at frame t+1.
        headset_velocity: [(B,) 6] measured linear (m/s) then angular (rad/s)
            headset velocity, world axes, from frame t to t+1.
        T_head_headset: [(B,) 4, 4] the headset's mount on the avatar's Head joint.
        body_weight: [(B,)] the avatar's weight m g (N).
        state: the simulated body's state at frame t (proprioception).
    """

    images: np.ndarray | None
    headset_pose: np.ndarray
    headset_velocity: np.ndarray
    T_head_headset: np.ndarray
    body_weight: np.ndarray
    state: SimState

    @property
    def batched(self) -> bool:
        return self.headset_pose.ndim == 3

    def simulated_headset(self) -> tuple[np.ndarray, np.ndarray]:
        """The simulated headset: its pose [(B,) 4, 4] (the simulated Head through the
        mount) and velocity [(B,) 6] (linear at the headset origin, then angular)."""
        T = self.state.head_pose() @ self.T_head_headset
        w = self.state.body_angvel[..., HEAD, :]
        lever = T[..., :3, 3] - self.state.body_pos[..., HEAD, :]
        v = self.state.body_linvel[..., HEAD, :] + np.cross(w, lever)
        return T, np.concatenate([v, w], axis=-1)


class Policy(abc.ABC):
    """A method: ``reset()`` between episodes, ``act(observation) -> Action``.

    ``act`` of a batched observation returns an :class:`Action` with batched
    arrays (pd_targets [B, 69], residual [B, 6] or None); ``reset(mask)`` forgets
    the memory of the environments where ``mask`` [B] is true (all if None).
    """

    name: str = "policy"
    uses_images: bool = True  # False: observations may come without images (they are not read)

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Forget per-episode memory (default: none)."""

    @abc.abstractmethod
    def act(self, observation: Observation) -> Action:
        """The command for the next control step."""
