"""The paper's "no distillation" ablation: the SimXR student trained by PPO from scratch.

The same network, inputs and episodes as :mod:`.distill` (it subclasses that
trainer: sampling, evaluation, hard negatives, checkpoints and resuming are
the same), but no teacher: the student's Gaussian policy (its network's output
as the mean, a learned state-independent log standard deviation) explores, the
reward is PHC's imitation reward against the reference
(:mod:`simxr_bench.teachers.ppo.reward`, which only the trainer reads), and
PPO (clipped surrogate, GAE) updates the student and a critic. The critic is an
MLP on the student's normalised proprioception and headset feature and its
image latent (detached, so only the actor's loss trains the backbone).

Where the student predicts a residual (``residual``), the Gaussian covers its
six numbers too and :func:`~simxr_bench.policies.action_space.decode` holds the
sampled wrench to the same ``residual_bound`` x body weight as the distilled
students': the ablation then differs from them by its training signal alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from ..layers import mlp
from ..policies.action_space import action_dim, decode
from ..policies.inputs import as_tensors, student_inputs
from ..sim.batched import BatchedEnv
from ..sim.features import PROPRIO_DIM
from ..sim.success import Termination
from ..teachers.ppo.task import step_reward
from ..teachers.ppo.trainer import advantages, ppo_loss
from .distill import DistillConfig, DistillTrainer


@dataclass(frozen=True)
class RLConfig(DistillConfig):
    """:class:`~.distill.DistillConfig` plus PPO's settings (the teacher fields are unused)."""

    lr: float = 3e-4
    gamma: float = 0.95
    lam: float = 0.95
    clip: float = 0.2
    value_coef: float = 1.0
    init_log_std: float = -1.6
    max_grad_norm: float = 1.0


class Critic(nn.Module):
    def __init__(self, width: int):
        super().__init__()
        self.net = mlp([width, 512, 256, 1])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x).squeeze(-1)


class StudentPPOTrainer(DistillTrainer):
    """PPO on the student (module doc)."""

    config_type = RLConfig  # the loop's configuration (train/student.py fills it from the options)

    def check_configs(self) -> None:
        student, config = self.student_config, self.config
        if student.residual and student.residual_bound != config.teacher_residual:
            raise ValueError(
                f"the student's residual bound ({student.residual_bound}) must be the run's ({config.teacher_residual})"
            )

    @property
    def training_objective(self) -> str:
        return "ppo"

    def extra_modules(self) -> nn.ModuleDict:
        cfg: RLConfig = self.config
        width = PROPRIO_DIM + self.student_config.headset_dim + self.model.latent_dim
        log_std = nn.Parameter(torch.full((action_dim(self.student_config.residual),), cfg.init_log_std))
        return nn.ModuleDict({"critic": Critic(width), "log_std": nn.ParameterList([log_std])})

    def _open_env(self) -> BatchedEnv:
        env = BatchedEnv(
            self.config.num_envs,
            self.config.workers,
            rig=None,
            termination=Termination("head", head_distance=self.config.termination_distance),
            ray=self.config.ray,
        )
        env.set_clips({s: self.stream.reference(s) for s in self.train_seqs})
        return env

    def _heads(self, proprio, headset, latent) -> tuple[torch.Tensor, torch.Tensor]:
        """Action means and values of inputs with their image latents (the latent provider's)."""
        m = self.model
        parts = [m.proprio_norm(proprio)]
        if m.headset_norm is not None:
            parts.append(m.headset_norm(headset))
        mean, _ = m(proprio, headset, None, latent=latent)
        value = self.extra["critic"](torch.cat([*parts, latent.detach()], dim=-1))
        return mean, value

    def _dist(self, mean: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(mean, self.extra["log_std"][0].exp().expand_as(mean))

    def collect(self, env: BatchedEnv) -> tuple[dict[str, np.ndarray], list[int]]:
        cfg, n = self.config, self.config.num_envs
        draws = [self._draw((self.epoch, "start", i)) for i in range(n)]
        names = [d[0] for d in draws]
        step = env.reset(range(n), names, [d[1] for d in draws])
        gen = torch.Generator().manual_seed(cfg.seed * 7_000_003 + self.epoch)
        length = np.zeros(n, dtype=np.int64)
        ended: list[int] = []
        keys = ("proprio", "headset", "image_sequence", "image_frame", "act", "logp", "val", "rew", "done")
        buf: dict[str, list] = {k: [] for k in keys}
        for t in range(cfg.horizon):
            inputs, sequence, frame = self._inputs(names, step)
            with torch.no_grad():
                mean, value = self._heads(*self._tensors(inputs, sequence, frame))
                dist = self._dist(mean)
                act = mean + dist.stddev * torch.randn(mean.shape, generator=gen).to(self.device)
                logp = dist.log_prob(act).sum(-1)
            act, logp, value = act.cpu(), logp.cpu(), value.cpu()
            student = self.student_config
            bound = student.residual_bound if student.residual else None
            pd, res = decode(act.double().numpy(), step.state, step.weight, bound)
            nxt = env.step(pd, res)
            rew = step_reward(nxt)
            length += 1
            done = nxt.done | (length >= cfg.episode_length)
            for k, v in zip(
                keys,
                (
                    inputs.proprio,
                    inputs.headset,
                    sequence,
                    frame,
                    act.numpy(),
                    logp.numpy(),
                    value.numpy(),
                    rew.astype(np.float32),
                    done.astype(np.float32),
                ),
            ):
                if v is not None:
                    buf[k].append(v)
            restart = np.flatnonzero(done)
            if restart.size:
                nxt = self._restart(env, restart, t, names, length, ended)
            step = nxt
        inputs, sequence, frame = self._inputs(names, step)
        with torch.no_grad():
            last_val = self._heads(*self._tensors(inputs, sequence, frame))[1].cpu().numpy()
        data = {k: np.stack(v) for k, v in buf.items() if v}
        data["adv"] = advantages(data["rew"], data["val"], data["done"], last_val, cfg.gamma, cfg.lam)
        data["ret"] = data["adv"] + data["val"]
        data["label"] = data["act"]  # the trainer counts samples by this field
        return data, ended

    def _inputs(self, names: list[str], step):
        """The student's inputs and the image keys of environments following ``names`` at ``step``."""
        sequence, frame = self.image_keys(names, step.frame)
        obs = self.stream.observe(names, step.frame, step.state, self.latents.needs_images)
        return student_inputs(self.student_config, obs, self.latents.rollout(sequence, frame)), sequence, frame

    def _tensors(self, inputs, sequence, frame) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Proprioception, headset feature and image latent (the provider's, by the image keys)."""
        proprio, headset, _ = as_tensors(inputs, self.device)
        return proprio, headset, self.latents.latent(sequence, frame)

    def update(self, data: dict[str, np.ndarray]) -> float:
        cfg: RLConfig = self.config
        flat = {
            k: torch.from_numpy(np.ascontiguousarray(v.reshape(v.shape[0] * v.shape[1], *v.shape[2:]))).to(self.device)
            for k, v in data.items()
        }
        self.model.update_normalizers(flat["proprio"], flat["headset"] if self.student_config.headset else None)
        adv = (flat["adv"] - flat["adv"].mean()) / (flat["adv"].std() + 1e-8)
        gen = torch.Generator().manual_seed(cfg.seed * 1_000_003 + self.epoch)
        params = [*self.model.parameters(), *self.extra.parameters()]
        self.model.train()
        losses = []
        for _ in range(cfg.mini_epochs):
            for idx in torch.randperm(adv.shape[0], generator=gen).to(self.device).split(cfg.minibatch):
                keys = {k: flat[k][idx].cpu().numpy() for k in ("image_sequence", "image_frame")}
                mean, value = self._heads(flat["proprio"][idx], flat["headset"][idx], self._latent(keys))
                logp = self._dist(mean).log_prob(flat["act"][idx]).sum(-1)
                loss = ppo_loss(logp, flat["logp"][idx], adv[idx], cfg.clip)
                loss = loss + cfg.value_coef * (value - flat["ret"][idx]).pow(2).mean()
                self.opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
                self.opt.step()
                losses.append(float(loss.detach()))
        self.model.eval()
        return float(np.mean(losses))
