"""Training of KinPoly-v: supervised on the reference's next frame at the states the simulation visits.

One epoch (the loop of :mod:`.distill`, whose trainer this one extends):

1. every environment starts an episode at a random frame of a training
   sequence (uniform, or hard negatives after evaluations);
2. for ``horizon`` control steps KinPoly-v itself drives the simulation: the
   estimator predicts the next pose, the teacher tracks it
   (:class:`~simxr_bench.policies.kinpoly_v.policy.KinPolyVPolicy`). Each step
   stores the estimator's inputs at the visited state (the proprioception is the
   simulated body's) and the target, the reference's next frame as the imitator
   follows it: ``plan_qpos[t+1]`` and ``qvel[t+1]`` of the
   :class:`~simxr_bench.sim.reference.ReferenceMotion` rebuilt from the shard's
   ground truth (the clip with feet put on the floor and a 1-frame low-pass,
   :mod:`simxr_bench.sim.tracking_plan`), relative to the visited state
   (:mod:`~simxr_bench.policies.kinpoly_v.pose`). With ``teacher_mix`` β > 0 a share
   β of the steps (falling to 0 over ``teacher_mix_epochs``) is tracked towards the
   true next frame instead (a warm-up; 0 by default). Episodes end when the
   simulated headset is ``termination_distance`` (0.25 m) off the recorded one or
   after ``episode_length`` steps;
3. ``mini_epochs`` x (samples / ``minibatch``) Adam steps (aggregate and
   minibatches as :mod:`.distill`) minimise KinPoly's loss, per sample summed over
   components, mean over the minibatch::

       50 |Δp_root|^2 (m^2) + 50 |R_root - R*_root|_F^2 + 1 Σ_joints |R_j - R*_j|_F^2
       + 1 |v - v*|^2 (m/s, rad/s) + 10 Σ_bodies |x_b - x*_b|^2 (m^2)

   with rotations from 6D by Gram-Schmidt, v the 75 velocities (Pelvis linear in the
   heading frame, Pelvis angular in its own frame, hinge rates), x the 24 joint
   positions from a differentiable forward kinematics of predicted and target pose
   over the sequence's skeleton (heading frame, relative to the simulated Pelvis).

Evaluations, checkpoints (atomic; a resumed run is bit-for-bit the uninterrupted
one), seeding (:func:`simxr_data.randomness.rng_for`) and the run folder
(``checkpoint.pt``, ``config.json``, ``log.jsonl``, ``curve.png``) are those of
:mod:`.distill`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from simxr_data.randomness import rng_for

from ..policies.inputs import student_inputs
from ..policies.kinpoly_v.pose import (
    POSE_DIM,
    ROOT_POS,
    VEL,
    current_pose,
    forward_kinematics,
    next_pose,
    rotations,
)
from ..rollout.replay import FIELDS as REPLAY_FIELDS
from ..sim.batched import BatchedEnv, RefBatch
from ..sim.reference import TargetFrame
from ..sim.success import Termination
from .distill import DistillConfig, DistillTrainer

LABEL_DIM = 2 * POSE_DIM  # a sample's label: [target pose | the visited state's own pose], both (.pose)
TERMS = ("root_position", "root_rotation", "joint_rotation", "velocity", "body_position")


@dataclass(frozen=True)
class KinPolyTrainConfig(DistillConfig):
    """:class:`~.distill.DistillConfig` (the loop, the teacher, the optimiser) plus KinPoly's
    loss weights (``kin_poly.yml``: w_rp = w_rr = 50, w_p = 1, w_v = 1, w_ee = 10)."""

    root_position_weight: float = 50.0
    root_rotation_weight: float = 50.0
    joint_rotation_weight: float = 1.0
    velocity_weight: float = 1.0
    body_position_weight: float = 10.0

    def weights(self) -> dict[str, float]:
        return dict(
            zip(
                TERMS,
                (
                    self.root_position_weight,
                    self.root_rotation_weight,
                    self.joint_rotation_weight,
                    self.velocity_weight,
                    self.body_position_weight,
                ),
            )
        )


def kinpoly_loss(
    change: torch.Tensor, label: torch.Tensor, offsets: torch.Tensor, weights: dict[str, float]
) -> tuple[torch.Tensor, dict[str, float]]:
    """(weighted loss, each term's batch mean) of predicted changes [B, 222] against labels
    [B, 444] ([target | visited pose], :data:`LABEL_DIM`) with the samples' skeleton
    offsets [B, 24, 3] (module doc)."""
    target, pred = label[:, :POSE_DIM], label[:, POSE_DIM:] + change
    R_pred, L_pred = rotations(pred)
    R_true, L_true = rotations(target)
    x_pred = forward_kinematics(pred[:, ROOT_POS], R_pred, L_pred, offsets)
    x_true = forward_kinematics(target[:, ROOT_POS], R_true, L_true, offsets)
    terms = {
        "root_position": ((pred[:, ROOT_POS] - target[:, ROOT_POS]) ** 2).sum(-1),
        "root_rotation": ((R_pred - R_true) ** 2).sum((-2, -1)),
        "joint_rotation": ((L_pred - L_true) ** 2).sum((-3, -2, -1)),
        "velocity": ((pred[:, VEL] - target[:, VEL]) ** 2).sum(-1),
        "body_position": ((x_pred - x_true) ** 2).sum((-2, -1)),
    }
    total = sum(weights[k] * v.mean() for k, v in terms.items())
    return total, {k: float(v.detach().mean()) for k, v in terms.items()}


def true_frame(ref: RefBatch, i: int) -> TargetFrame:
    """Environment ``i``'s reference frame of a gathered batch (``qpos`` is the plan's pose:
    the batch carries no other); privileged, for the teacher-mix warm-up only."""
    return TargetFrame(
        -1,
        ref.plan_qpos[i],
        ref.qvel[i],
        ref.qacc[i],
        ref.plan_qpos[i],
        ref.body_pos[i],
        ref.body_rot[i],
        ref.body_linvel[i],
        ref.body_angvel[i],
    )


class KinPolyVTrainer(DistillTrainer):
    """Trains KinPoly-v on a dataset into a run folder (module doc). Sampling, episode
    restarts, image lookup, resume checks and the training-sequence evaluation are
    the distillation trainer's."""

    config_type = KinPolyTrainConfig  # the loop's configuration (train/student.py fills it from the options)

    curve = ("KinPoly loss (weighted)", "supervised loss")

    def check_configs(self) -> None:
        network, config = self.student_config, self.config
        if (network.teacher, network.teacher_residual) != (config.teacher, config.teacher_residual):
            raise ValueError(
                f"the network's teacher ({network.teacher}, bound {network.teacher_residual}) must be "
                f"the training's ({config.teacher}, bound {config.teacher_residual})"
            )

    def prepare(self) -> None:
        offsets = [np.asarray(self.stream.dataset.info(s)["skeleton_offsets"], np.float32) for s in self.train_seqs]
        self.offsets = torch.from_numpy(np.stack(offsets)).to(self.device)  # [S, 24, 3] per training sequence

    @property
    def training_objective(self) -> str:
        return "supervised"

    def _open_env(self) -> BatchedEnv:
        cfg = self.config
        env = BatchedEnv(
            cfg.num_envs,
            cfg.workers,
            rig=None,
            termination=Termination("head", head_distance=cfg.termination_distance),
            ray=cfg.ray,
        )
        env.set_clips({s: self.stream.reference(s) for s in self.train_seqs})
        return env

    # ------------------------------------------------------------ loop
    def collect(self, env: BatchedEnv) -> tuple[dict[str, np.ndarray], list[int]]:
        """One epoch's rollout: inputs and labels at the visited states, [horizon x envs]."""
        cfg, n = self.config, self.config.num_envs
        names, step = self.start_episodes(env)
        length = np.zeros(n, dtype=np.int64)
        ended: list[int] = []
        buf: dict[str, list] = {k: [] for k in REPLAY_FIELDS}
        network = self.student_config.network()
        beta = self.teacher_share(self.epoch)
        mix_rng = rng_for(cfg.seed, "dagger", self.epoch, "teacher-mix")
        for t in range(cfg.horizon):
            sequence, frame = self.image_keys(names, step.frame)
            obs = self.stream.observe(names, step.frame, step.state, self.latents.needs_images)
            inputs = student_inputs(network, obs, self.latents.rollout(sequence, frame))
            frames = self.policy.reference_frames(obs, self.policy.predict(inputs, step.state))
            if beta > 0:
                for i in np.flatnonzero(mix_rng.random(n) < beta):
                    frames[i] = true_frame(step.ref_next, int(i))
            action = self.policy.track(obs, frames)
            target = next_pose(step.state, step.ref_next.plan_qpos, step.ref_next.qvel)
            buf["label"].append(np.concatenate([target, current_pose(step.state)], axis=-1).astype(np.float32))
            buf["proprio"].append(inputs.proprio)
            buf["headset"].append(inputs.headset)
            buf["image_sequence"].append(sequence)
            buf["image_frame"].append(frame)
            nxt = env.step(action.pd_targets, action.residual)
            length += 1
            restart = np.flatnonzero(nxt.done | (length >= cfg.episode_length))
            if restart.size:
                nxt = self._restart(env, restart, t, names, length, ended)
                self.policy.reset(np.isin(np.arange(n), restart))
            step = nxt
        return {k: np.stack(v) for k, v in buf.items()}, ended

    def batch_loss(
        self, batch: dict[str, np.ndarray], b: dict[str, torch.Tensor]
    ) -> tuple[torch.Tensor, dict[str, float]]:
        """:func:`kinpoly_loss` of the predicted change, with the samples' skeletons."""
        change = self.model.predict(b["proprio"], b["headset"], None, self._latent(batch))
        offsets = self.offsets[torch.from_numpy(batch["image_sequence"]).to(self.device)]
        return kinpoly_loss(change, b["label"], offsets, self.config.weights())
