"""PPO training of the residual imitator on a motion library.

The loop of the PPO imitator (:mod:`simxr_bench.teachers.ppo.trainer`) with its shared
pieces (:mod:`..ppo.task`: PHC's observation and reward, seeded episode starts;
:mod:`..ppo.algorithm`: rollout storage, GAE, the clipped update): each iteration
collects ``steps_per_env`` control steps from ``num_envs`` environments
(:class:`~simxr_bench.sim.batched.BatchedEnv`), each imitating a clip of the training
set from a random start frame with early termination when any body (ankles and toes
aside) is more than 0.25 m from its reference; finished environments restart on another
clip. The action is the tracking controller's, corrected by the network
(:mod:`.imitator`); the controllers run in this process, one per environment, after one
batched network forward. The reward is PHC's minus ``residual_cost`` x the applied
residual force / body weight. The first ``critic_warmup`` iterations train the critic
alone and set the observation normaliser's statistics (the tracking controller's states),
which then stay fixed: a normaliser that moves under a trained actor moves its actions,
and PPO would see that as a change of policy. With ``eval_every`` (PHC's hard-negative
mining, :mod:`.evaluation`) every training clip runs from its first frame after every
``eval_every`` iterations; the clips SimXR's rule stops count one more failure each, and
``hard_share`` of the later episode starts are drawn in proportion to those counts.
Every random draw comes from :func:`simxr_data.randomness.rng_for` or seeded torch
generators, so a run is repeatable.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from simxr_data.motion import MotionClip

from ...rollout.sampler import SequenceSampler
from ...sim.batched import BatchedEnv, BatchStep
from ...sim.env import HumanoidEnv
from ...sim.humanoid import humanoid_for
from ...sim.reference import ReferenceMotion
from ...sim.success import TRAINING_TERMINATION
from ..ppo.algorithm import IterativeTrainer, Rollout, ppo_update
from ..ppo.task import EpisodeStarts, step_observation, step_reward
from .checkpoint import ResidualCheckpoint
from .config import ResidualConfig, ResidualTraining
from .evaluation import TrainingSetEvaluator
from .imitator import ResidualControllers


@dataclass(frozen=True)
class ResidualIterationLog:
    """One iteration's figures (rewards per control step; lengths in frames)."""

    iteration: int
    samples: int  # control steps simulated so far, this run and earlier ones
    mean_reward: float
    mean_episode_length: float  # of the episodes that ended this iteration (nan if none)
    episodes: int  # that ended this iteration
    residual_force: float  # mean applied residual force / body weight
    seconds: float  # this iteration's wall time (a pass over the training clips included)
    train_success: float | None = None  # after a pass over the training clips (SimXR's rule)
    failed: int | None = None  # clips that pass stopped


def prepare_references(clips: dict[str, MotionClip | ReferenceMotion]) -> dict[str, ReferenceMotion]:
    """Each clip as the simulator's reference (floor levelled, plan), on its own skeleton's humanoid."""
    envs: dict[bytes, HumanoidEnv] = {}
    refs = {}
    for name, clip in clips.items():
        if isinstance(clip, ReferenceMotion):
            refs[name] = clip
            continue
        key = clip.skeleton.offsets.tobytes()
        if key not in envs:
            envs[key] = HumanoidEnv(humanoid_for(clip.skeleton))
        refs[name] = envs[key].reference_for(clip, name)
    return refs


class ResidualTrainer(IterativeTrainer):
    """Runs the loop of the module doc; :meth:`train` returns the checkpoint.

    ``dataset`` (library, split, ...) is recorded in the checkpoint; ``checkpoint``
    resumes a run (its config wins over ``policy``)."""

    def __init__(
        self,
        clips: dict[str, MotionClip | ReferenceMotion],
        training: ResidualTraining | None = None,
        policy: ResidualConfig | None = None,
        checkpoint: ResidualCheckpoint | None = None,
        dataset: dict | None = None,
    ):
        if not clips:
            raise ValueError("no training clips")
        self.training = training = training or ResidualTraining()
        self.config = config = training.ppo
        self.refs = prepare_references(clips)
        torch.manual_seed(config.seed)
        torch.set_num_threads(1)  # the simulation workers have the other cores; more threads only contend
        self.ckpt = checkpoint or ResidualCheckpoint.fresh(policy or ResidualConfig())
        if checkpoint is not None and checkpoint.rng is not None:
            torch.set_rng_state(checkpoint.rng)
        self.policy = self.ckpt.config
        self.model = self.ckpt.model
        self.ckpt.train_config = training.to_dict()
        frames = sum(r.num_frames for r in self.refs.values())
        self.ckpt.dataset = {**(dataset or {}), "sequences": len(self.refs), "frames": frames}
        self.opt = torch.optim.Adam(self.model.parameters(), lr=config.lr)
        if checkpoint is not None and checkpoint.optimizer is not None:
            self.opt.load_state_dict(checkpoint.optimizer)
        lengths = {n: r.num_frames for n, r in self.refs.items()}
        self.sampler = None
        if training.eval_every:
            self.sampler = SequenceSampler(sorted(lengths), uniform_share=1.0 - training.hard_share)
            self.sampler.failures[:] = [self.ckpt.failures.get(n, 0) for n in self.sampler.sequences]
        self.starts = EpisodeStarts(lengths, config.seed, "residual-start", self.ckpt.starts, self.sampler)
        self.evaluator: TrainingSetEvaluator | None = None
        self.controllers = ResidualControllers(self.policy, config.num_envs)
        self.env = BatchedEnv(config.num_envs, config.workers, termination=TRAINING_TERMINATION, ray=config.ray)
        self.env.set_clips(self.refs)
        self.names = [""] * config.num_envs
        self.episode_len = np.zeros(config.num_envs, dtype=np.int64)

    def _reset(self, ids: np.ndarray) -> BatchStep:
        names, frames = self.starts.draw(len(ids))
        for i, name in zip(ids.tolist(), names):
            self.names[i] = name
            self.controllers.reset(i, self.refs[name].skeleton)
        self.episode_len[ids] = 0
        return self.env.reset(ids.tolist(), names, frames)

    def collect(self, step: BatchStep) -> tuple[dict, BatchStep, list[int], float]:
        """One iteration's rollout: (samples [S, N, ...] with advantages and returns, the
        state after it, lengths of the episodes that ended, mean applied residual force)."""
        cfg, n = self.config, self.config.num_envs
        rollout = Rollout()
        finished: list[int] = []
        force = 0.0
        for _ in range(cfg.steps_per_env):
            obs = step_observation(step)
            act, logp, val = self.model.act(obs)
            states = [step.state.index(i) for i in range(n)]
            refs_next = [self.refs[self.names[i]].frame(int(step.frame[i]) + 1) for i in range(n)]
            actions = self.controllers.act(states, refs_next, act)
            nxt = self.env.step(actions.pd_targets, actions.residual)
            rew = step_reward(nxt) - self.training.residual_cost * actions.residual_force
            force += float(actions.residual_force.mean())
            step = self._stored(rollout, finished, obs, act, logp, val, rew, nxt)
        data = rollout.finish(self.model.act(step_observation(step))[2], cfg.gamma, cfg.lam)
        return data, step, finished, force / cfg.steps_per_env

    def evaluate(self) -> tuple[float, int]:
        """A pass over the training clips (:mod:`.evaluation`); the failures go to the
        sampler. Returns (success rate, failed clips)."""
        if self.evaluator is None:
            cfg = self.config
            self.evaluator = TrainingSetEvaluator(self.policy, self.refs, cfg.num_envs, cfg.workers)
        self.model.eval()
        result = self.evaluator.run(self.model)
        self.sampler.update(result.failed)
        self.ckpt.failures = {n: int(c) for n, c in zip(self.sampler.sequences, self.sampler.failures) if c}
        return result.success, len(result.failed)

    def _save(self, out: str | Path) -> None:
        self.ckpt.optimizer = self.opt.state_dict()
        self.ckpt.rng = torch.get_rng_state()
        self.ckpt.starts = self.starts.drawn
        self.ckpt.save(out)

    def _close(self) -> None:
        self.env.close()
        if self.evaluator is not None:
            self.evaluator.close()

    def _learn(self, data: dict, finished: list[int], force: float, start: float) -> ResidualIterationLog:
        cfg = self.config
        warm = self.ckpt.iteration < self.training.critic_warmup
        ppo_update(self.model, self.opt, data, cfg, cfg.seed + self.ckpt.iteration, not warm, warm)
        self.ckpt.iteration += 1
        self.ckpt.samples += cfg.num_envs * cfg.steps_per_env
        every = self.training.eval_every
        success, failed = self.evaluate() if every and self.ckpt.iteration % every == 0 else (None, None)
        seconds = time.perf_counter() - start
        self.ckpt.seconds += seconds
        log = ResidualIterationLog(
            self.ckpt.iteration,
            self.ckpt.samples,
            float(data["rew"].mean()),
            float(np.mean(finished)) if finished else float("nan"),
            len(finished),
            force,
            seconds,
            success,
            failed,
        )
        self.ckpt.history.append(asdict(log))
        return log
