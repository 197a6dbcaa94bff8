"""KinPoly-v behind the :class:`~simxr_bench.policies.base.Policy` interface.

Each control step, per environment:

1. the estimator predicts the next frame's pose and velocity from SimXR's inputs
   (:meth:`KinPolyVPolicy.predict`; the same
   :func:`~simxr_bench.policies.simxr.policy.student_inputs` as SimXR);
2. the prediction becomes a :class:`~simxr_bench.sim.reference.TargetFrame`
   (:meth:`KinPolyVPolicy.reference_frames`): ``qpos`` and ``plan_qpos`` the
   predicted pose, ``qvel`` the predicted velocity (predicted directly, as the
   SimXR paper's KinPoly-v; finite differences of poses made its imitator fall),
   ``qacc`` the finite difference of consecutive predicted velocities (from the
   simulated velocity at an episode's first step), body positions, rotations and
   velocities from MuJoCo's kinematics of (qpos, qvel), the headset through the
   observation's mount; ``index`` is -1 (not a frame of any clip);
3. the teacher imitator (tracking, residual bound from the checkpoint's
   configuration) tracks that frame from the simulated state and its
   :class:`~simxr_bench.teachers.base.Action` is returned
   (:meth:`KinPolyVPolicy.track`).

The true reference is never read. The imitator needs the simulated body's
humanoid: its skeleton is read off the simulated joint positions and rotations
(the avatar's own body, :func:`.pose.body_offsets`), so datasets with
per-sequence body shapes work. Per environment the policy remembers the
teacher's warm start and the previous predicted velocity; ``reset(mask)``
forgets them.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import torch

from simxr_data.skeleton import DEFAULT_SKELETON, Skeleton

from ...sim.humanoid import Humanoid, humanoid_for
from ...sim.reference import TargetFrame
from ...sim.state import SimState, read_state
from ...teachers.base import Action, Imitator
from ...teachers.registry import make_teacher
from ..base import Observation, Policy
from ..inputs import StudentInputs, as_tensors, batch_one, latent_tensor, student_inputs
from .config import KinPolyVConfig
from .model import KinPolyNet
from .pose import body_offsets, current_pose, to_qpos_qvel

SKELETON_ATOL = 1e-6  # m: bodies whose offsets agree this well are the same body
_MAX_SKELETONS = 64


@dataclass
class _Slot:
    """One environment's imitator and memory."""

    humanoid: Humanoid
    teacher: Imitator
    data: mujoco.MjData
    prev_qvel: np.ndarray | None = None

    def frame(
        self, qpos: np.ndarray, qvel: np.ndarray, sim_qvel: np.ndarray, T_head_headset: np.ndarray
    ) -> TargetFrame:
        """The reference frame of a predicted (qpos [76], qvel [75]) (module doc, step 2)."""
        m, d = self.humanoid.model, self.data
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        body = read_state(m, d)
        previous = sim_qvel if self.prev_qvel is None else self.prev_qvel
        qacc = (qvel - previous) / self.humanoid.control_dt
        self.prev_qvel = qvel.copy()
        return TargetFrame(
            -1,
            body.qpos,
            body.qvel,
            qacc,
            body.qpos,
            body.body_pos,
            body.body_rot,
            body.body_linvel,
            body.body_angvel,
            body.head_pose() @ T_head_headset,
        )


class KinPolyVPolicy(Policy):
    """The estimator's prediction, executed by the teacher imitator (module doc)."""

    name = "kinpoly_v"

    def __init__(self, model: KinPolyNet):
        self.model = model.eval()
        self.config: KinPolyVConfig = model.kinpoly
        self.network = model.config  # the SimXR part: which inputs are built
        self._slots: list[_Slot | None] = []
        self._skeletons: list[Skeleton] = [DEFAULT_SKELETON]

    @property
    def uses_images(self) -> bool:
        return self.config.vision

    def reset(self, mask: np.ndarray | None = None) -> None:
        for i, slot in enumerate(self._slots):
            if slot is not None and (mask is None or bool(mask[i])):
                slot.prev_qvel = None
                slot.teacher.reset()

    # ------------------------------------------------------------ the three steps
    @torch.no_grad()
    def predict(self, inputs: StudentInputs, state: SimState) -> np.ndarray:
        """Predicted next poses [B, 222] (:mod:`.pose`, relative to ``state``)."""
        device = self.model.proprio_norm.mean.device
        proprio, head, images = as_tensors(inputs, device)
        latent = latent_tensor(inputs, device)
        change = self.model.predict(proprio, head, images, latent).double().cpu().numpy()
        return current_pose(state) + change

    def reference_frames(self, obs: Observation, poses: np.ndarray) -> list[TargetFrame]:
        """One :class:`TargetFrame` per environment of predicted poses [B, 222] (module doc)."""
        slots = self._fit(obs.state)
        qpos, qvel = to_qpos_qvel(poses, obs.state)
        return [slot.frame(qpos[i], qvel[i], obs.state.qvel[i], obs.T_head_headset[i]) for i, slot in enumerate(slots)]

    def track(self, obs: Observation, frames: list[TargetFrame]) -> Action:
        """The teacher's batched action towards ``frames`` from the simulated states."""
        slots = self._fit(obs.state)
        n = len(frames)
        pd, res = np.empty((n, 69)), np.zeros((n, 6))
        with_residual = False
        for i, (slot, frame) in enumerate(zip(slots, frames)):
            act = slot.teacher.act(obs.state.index(i), frame)
            pd[i] = act.pd_targets
            if act.residual is not None:
                res[i], with_residual = act.residual, True
        return Action(pd, res if with_residual else None)

    def act(self, observation: Observation) -> Action:
        single = not observation.batched
        obs = batch_one(observation) if single else observation
        poses = self.predict(student_inputs(self.network, obs), obs.state)
        action = self.track(obs, self.reference_frames(obs, poses))
        if single:
            return Action(action.pd_targets[0], None if action.residual is None else action.residual[0])
        return action

    # ------------------------------------------------------------ imitators per environment
    def _fit(self, state: SimState) -> list[_Slot]:
        """The slots of a batch, each with an imitator built on its simulated body."""
        offsets = body_offsets(state.body_pos, state.body_rot)
        if len(self._slots) != offsets.shape[0]:
            self._slots = [None] * offsets.shape[0]
        for i, off in enumerate(offsets):
            slot = self._slots[i]
            if slot is None or not np.allclose(slot.humanoid.skeleton.offsets[1:], off[1:], atol=SKELETON_ATOL):
                humanoid = humanoid_for(self._skeleton(off))
                teacher = make_teacher(self.config.teacher, humanoid, residual_bound=self.config.teacher_residual)
                self._slots[i] = _Slot(humanoid, teacher, mujoco.MjData(humanoid.model))
        return self._slots

    def _skeleton(self, offsets: np.ndarray) -> Skeleton:
        for skeleton in self._skeletons:
            if np.allclose(skeleton.offsets[1:], offsets[1:], atol=SKELETON_ATOL):
                return skeleton
        skeleton = Skeleton(offsets)
        self._skeletons = [*self._skeletons[-(_MAX_SKELETONS - 1) :], skeleton]
        return skeleton
