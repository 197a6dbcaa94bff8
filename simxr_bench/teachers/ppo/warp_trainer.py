"""The PPO imitator's training loop on MuJoCo Warp, every tensor on the simulation's device.

:class:`WarpPPOTrainer` is :class:`~.trainer.PPOTrainer` (the same iterations,
PPO update, checkpoint and history) with its environments on
:class:`~simxr_bench.sim.warp_env.WarpImitationEnv`: the observation and the
reward are PHC's (:mod:`simxr_bench.sim.torch_features`, float32), the
policy samples on the same device and the rollout stays there, so on a GPU
the CPU only launches work. Episode starts are drawn as on the CPU path
(:class:`~.task.EpisodeStarts`, the same seeded sequence).

The checkpoint is the PPO imitator's (``--teacher ppo:PATH`` runs it on MuJoCo
C; the physics there is PGS in float64, so it sees slightly other dynamics
than it was trained on). Its history's first entry records ``engine`` and
``device``.
"""

from __future__ import annotations

import numpy as np
import torch

from simxr_data.motion import MotionClip

from ...sim.torch_features import imitation_observation, imitation_reward
from ...sim.warp_env import WarpImitationEnv, WarpStep
from .algorithm import Rollout
from .policy import pd_targets
from .trainer import PPOTrainer


def warp_observation(step: WarpStep) -> torch.Tensor:
    """PHC's observations [N, 934] (float32) of a step's states towards ``step.ref_next``."""
    return imitation_observation(*step.state.tensors(), *step.ref_next.tensors()).float()


def warp_reward(step: WarpStep) -> torch.Tensor:
    """PHC's reward [N] of a step's states against ``step.ref`` (power penalty included); 0
    for a world whose state is no longer finite (it terminated this step)."""
    r = imitation_reward(*step.state.tensors(), *step.ref.tensors(), step.power)
    return torch.where(torch.isfinite(r), r, torch.zeros_like(r))


class WarpPPOTrainer(PPOTrainer):
    """:class:`~.trainer.PPOTrainer` on MuJoCo Warp (module doc); ``config.device`` picks the device."""

    def _make_env(self, clips: dict[str, MotionClip]) -> tuple[WarpImitationEnv, torch.device]:
        cfg = self.config
        env = WarpImitationEnv(cfg.num_envs, WarpImitationEnv.references_for(clips), device=cfg.device)
        self.episode_steps = torch.zeros(cfg.num_envs, dtype=torch.long, device=env.device)
        return env, env.device

    def _reset(self, ids) -> WarpStep:
        ids = torch.as_tensor(np.asarray(ids) if not isinstance(ids, torch.Tensor) else ids, device=self.env.device)
        names, frames = self.starts.draw(int(ids.numel()))
        self.episode_steps[ids] = 0
        return self.env.reset(ids, self.env.bank.clip_ids(names), torch.as_tensor(frames))

    def collect(self, step: WarpStep) -> tuple[dict, WarpStep, list[int], float]:
        cfg = self.config
        rollout = Rollout()
        finished: list[int] = []
        for _ in range(cfg.steps_per_env):
            obs = warp_observation(step)
            act, logp, val = self.model.act_tensor(obs)
            nxt = self.env.step(pd_targets(self.model.config, act, step.ref_next_plan_qpos))
            rew = warp_reward(nxt)
            self.episode_steps += 1
            rollout.add(obs, act, logp, val, rew, nxt.done)
            ended = torch.nonzero(nxt.done).squeeze(-1)
            if ended.numel():
                finished += self.episode_steps[ended].tolist()
                nxt = self._reset(ended)
            step = nxt
        data = rollout.finish(self.model.act_tensor(warp_observation(step))[2], cfg.gamma, cfg.lam)
        return data, step, finished, float(data["rew"].mean())


__all__ = ["WarpPPOTrainer", "warp_observation", "warp_reward"]
