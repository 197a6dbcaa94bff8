"""Reading the simulated humanoid's state out of MuJoCo into plain arrays."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from simxr_data.skeleton import JOINT_INDEX

HEAD = JOINT_INDEX["Head"]


@dataclass(frozen=True)
class SimState:
    """The humanoid's state, world frame (Z up, metres, seconds).

    Leading batch dimensions are allowed (the batched environment stacks states).
    """

    qpos: np.ndarray  # [..., 76] MuJoCo layout (see simxr_bench.sim.humanoid)
    qvel: np.ndarray  # [..., 75]
    body_pos: np.ndarray  # [..., 24, 3] joint positions (m)
    body_rot: np.ndarray  # [..., 24, 3, 3] global joint rotations
    body_linvel: np.ndarray  # [..., 24, 3] joint linear velocities (m/s)
    body_angvel: np.ndarray  # [..., 24, 3] body angular velocities (rad/s)

    def positions(self) -> tuple[mujoco.MjModel, mujoco.MjData] | None:
        """The environment's model and data whose position stage (kinematics, mass
        matrix, contacts, constraint Jacobian) was computed at this ``qpos``, while
        they still are (the environment has not stepped on); else None. Lets a
        teacher reuse what the physics computed instead of recomputing it."""
        source = self.__dict__.get("_positions")
        if source is None:
            return None
        return source if source[1].qpos.tobytes() == self.qpos.tobytes() else None  # same bits: not stepped on

    def __getstate__(self) -> dict:  # the MjData reference stays in its process
        return {k: v for k, v in self.__dict__.items() if k != "_positions"}

    def head_pose(self) -> np.ndarray:
        """T_world_head [..., 4, 4] of the simulated Head joint."""
        T = np.zeros((*self.body_pos.shape[:-2], 4, 4))
        T[..., :3, :3] = self.body_rot[..., HEAD, :, :]
        T[..., :3, 3] = self.body_pos[..., HEAD, :]
        T[..., 3, 3] = 1.0
        return T

    @staticmethod
    def stack(states: list[SimState]) -> SimState:
        """Batch states along a new leading axis."""
        return SimState(*(np.stack([getattr(s, f) for s in states]) for f in _FIELDS))

    def index(self, i) -> SimState:
        """One element (or a sub-batch) of a batched state."""
        return SimState(*(getattr(self, f)[i] for f in _FIELDS))


_NEXT, _AFTER_NEXT = np.array([1, 2, 0]), np.array([2, 0, 1])  # cyclic index shifts of xyz
_FIELDS = ("qpos", "qvel", "body_pos", "body_rot", "body_linvel", "body_angvel")


def read_state(model: mujoco.MjModel, data: mujoco.MjData) -> SimState:
    """The state after the last ``mj_step`` / ``mj_forward`` (positions and velocities
    consistent with ``data.qpos`` / ``data.qvel``: call ``mj_kinematics`` and
    ``mj_comVel`` if those changed since).

    ``cvel`` holds (angular, linear) velocity at the subtree centre of mass of
    the tree root in world axes; the linear velocity at a body origin is
    v_com + w x (x_body - c).
    """
    pos = data.xpos[1:].copy()
    rot = data.xmat[1:].reshape(-1, 3, 3).copy()
    cvel = data.cvel[1:]
    omega = cvel[:, :3].copy()
    r = pos - data.subtree_com[1]  # body 1, a child of the world, is the tree's root
    # omega x r, component k = omega[k+1] r[k+2] - omega[k+2] r[k+1] (indices mod 3)
    cross = omega.take(_NEXT, 1) * r.take(_AFTER_NEXT, 1) - omega.take(_AFTER_NEXT, 1) * r.take(_NEXT, 1)
    linvel = cvel[:, 3:] + cross
    return SimState(data.qpos.copy(), data.qvel.copy(), pos, rot, linvel, omega)


def read_state_with_positions(model: mujoco.MjModel, data: mujoco.MjData) -> SimState:
    """:func:`read_state` of data whose position stage is current (after ``mj_step1`` /
    ``mj_forward``), remembering them for :meth:`SimState.positions`."""
    state = read_state(model, data)
    object.__setattr__(state, "_positions", (model, data))
    return state
