"""PPO training of the imitator on a motion library.

Each iteration collects ``steps_per_env`` control steps from ``num_envs``
environments (:class:`~simxr_bench.sim.batched.BatchedEnv` on MuJoCo C worker
processes; ``engine="warp"``: :class:`~.warp_trainer.WarpPPOTrainer`, the same
loop with MuJoCo Warp and every tensor on its device; :func:`~.engine.ppo_trainer`
picks one), each imitating a
clip of the training split from a random start frame, with PHC's observation
(934-d) and reward (:mod:`.reward`) and early termination when any body
(ankles and toes aside) is more than 0.25 m from its reference; finished
environments restart on another clip. Then PPO (clipped surrogate, GAE) updates
the actor-critic for ``epochs`` passes of ``minibatch``-sized batches. No
residual force. Every random draw comes from :func:`simxr_data.randomness.rng_for`
and torch is seeded, so a run is repeatable.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from simxr_data.motion import MotionClip

from ...sim.batched import BatchedEnv, BatchStep
from ...sim.success import TRAINING_TERMINATION
from .algorithm import IterativeTrainer, Rollout, advantages, ppo_loss, ppo_update
from .policy import ActorCritic, Checkpoint, PolicyConfig, pd_targets
from .task import EpisodeStarts, step_observation, step_reward

__all__ = ["IterationLog", "PPOConfig", "PPOTrainer", "advantages", "ppo_loss"]  # the last two: ppo_student's


@dataclass(frozen=True)
class PPOConfig:
    iterations: int = 100
    num_envs: int = 16
    workers: int = 2
    steps_per_env: int = 32
    epochs: int = 4
    minibatch: int = 512
    lr: float = 3e-4
    gamma: float = 0.95
    lam: float = 0.95
    clip: float = 0.2
    value_coef: float = 1.0
    entropy_coef: float = 0.0
    max_grad_norm: float = 1.0
    desired_kl: float | None = None  # adaptive Adam step (rsl_rl's schedule; algorithm.adapt_lr), None: fixed lr
    seed: int = 0
    ray: str | None = None  # simulation workers on Ray actors ("local", "auto" or an address; BatchedEnv)
    engine: str = "mujoco"  # "mujoco" (MuJoCo C, PGS, worker processes) | "warp" (MuJoCo Warp, Newton)
    device: str | None = None  # the warp engine's device ("cuda:0", "cpu"; None: Warp's preferred)

    def __post_init__(self) -> None:
        if self.engine not in ("mujoco", "warp"):
            raise ValueError(f"engine must be 'mujoco' or 'warp', got {self.engine!r}")
        if self.engine == "warp" and (self.ray is not None or self.workers):
            raise ValueError("the warp engine steps every environment in one process: no workers, no Ray")


@dataclass(frozen=True)
class IterationLog:
    iteration: int
    env_steps: int
    mean_reward: float  # per step
    mean_episode_length: float  # frames of the episodes that ended this iteration (nan if none)
    episodes: int
    seconds: float


class PPOTrainer(IterativeTrainer):
    """Runs the loop of the module doc; :meth:`train` returns the checkpoint."""

    def __init__(
        self,
        clips: dict[str, MotionClip],
        config: PPOConfig = PPOConfig(),
        policy: PolicyConfig | None = None,
        checkpoint: Checkpoint | None = None,
    ):
        if not clips:
            raise ValueError("no training clips")
        self.starts = EpisodeStarts({n: c.num_frames for n, c in clips.items()}, config.seed, "ppo-reset")
        self.config = config
        torch.manual_seed(config.seed)
        torch.set_num_threads(1)  # the simulation workers have the other cores; more threads only contend
        policy = policy or PolicyConfig()
        self.ckpt = checkpoint or Checkpoint(policy, ActorCritic(policy))
        self.env, device = self._make_env(clips)
        self.model = self.ckpt.model.to(device)
        self.opt = torch.optim.Adam(self.model.parameters(), lr=config.lr)
        self.episode_len = np.zeros(config.num_envs, dtype=np.int64)

    def _make_env(self, clips: dict[str, MotionClip]) -> tuple[BatchedEnv, torch.device]:
        """The environments, and the device the model runs on next to them."""
        cfg = self.config
        env = BatchedEnv(cfg.num_envs, cfg.workers, termination=TRAINING_TERMINATION, ray=cfg.ray)
        env.set_clips(clips)
        return env, torch.device("cpu")

    def _reset(self, ids: np.ndarray) -> BatchStep:
        names, frames = self.starts.draw(len(ids))
        self.episode_len[ids] = 0
        return self.env.reset(ids.tolist(), names, frames)

    def collect(self, step: BatchStep) -> tuple[dict, BatchStep, list[int], float]:
        cfg = self.config
        rollout = Rollout()
        finished: list[int] = []
        for _ in range(cfg.steps_per_env):
            obs = step_observation(step)
            act, logp, val = self.model.act(obs)
            nxt = self.env.step(pd_targets(self.model.config, act.astype(np.float64), step.ref_next.plan_qpos))
            rew = step_reward(nxt)
            step = self._stored(rollout, finished, obs, act, logp, val, rew, nxt)
        data = rollout.finish(self.model.act(step_observation(step))[2], cfg.gamma, cfg.lam)  # [S, N, ...]
        return data, step, finished, float(data["rew"].mean())

    def update(self, data: dict) -> None:
        ppo_update(self.model, self.opt, data, self.config, self.config.seed + self.ckpt.iteration)

    def _save(self, out: str | Path) -> None:
        self.ckpt.save(out)

    def _close(self) -> None:
        self.env.close()

    def _learn(self, data: dict, finished: list[int], mean_rew: float, start: float) -> IterationLog:
        cfg = self.config
        self.update(data)
        self.ckpt.iteration += 1
        log = IterationLog(
            self.ckpt.iteration,
            cfg.num_envs * cfg.steps_per_env,
            mean_rew,
            float(np.mean(finished)) if finished else float("nan"),
            len(finished),
            time.perf_counter() - start,
        )
        self.ckpt.history.append({**asdict(log), "config": asdict(cfg)} if log.iteration == 1 else asdict(log))
        return log
