"""PPO's pieces shared by the imitators' trainers: rollout storage, GAE, the clipped update, the loop.

A trainer collects ``S`` control steps of ``N`` environments into a
:class:`Rollout` (arrays [S, N, ...]: numpy arrays, or torch tensors on the
simulation's device for the GPU-resident trainer), closes it with the values after the last
step (:meth:`Rollout.finish`: GAE advantages and returns) and runs
:func:`ppo_update` on an actor-critic with a running observation normaliser
(``norm``), a Gaussian ``distribution(obs)`` and a ``value(obs)`` head, such as
:class:`~simxr_bench.teachers.ppo.policy.ActorCritic`. Everything random is drawn
from generators seeded by the caller.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from torch import nn

ROLLOUT_KEYS = ("obs", "act", "logp", "val", "rew", "done")


class UpdateSettings(Protocol):
    """The PPO settings :func:`ppo_update` reads (:class:`~.trainer.PPOConfig` has them)."""

    epochs: int
    minibatch: int
    clip: float
    value_coef: float
    entropy_coef: float
    max_grad_norm: float
    desired_kl: float | None  # adaptive step size (None: the optimiser's fixed one)


def advantages(
    rew: np.ndarray, val: np.ndarray, done: np.ndarray, last_val: np.ndarray, gamma: float, lam: float
) -> np.ndarray:
    """GAE(gamma, lambda) advantages [S, N] of rewards, values and done flags [S, N]
    (done[t]: the episode ended after step t) and the values after the last step [N];
    numpy arrays or torch tensors (the result is of the same kind)."""
    zeros_like = torch.zeros_like if isinstance(rew, torch.Tensor) else np.zeros_like
    adv = zeros_like(rew)
    gae = zeros_like(rew[0])
    for t in reversed(range(rew.shape[0])):
        nv = last_val if t == rew.shape[0] - 1 else val[t + 1]
        nonterm = 1.0 - done[t]
        gae = rew[t] + gamma * nv * nonterm - val[t] + gamma * lam * nonterm * gae
        adv[t] = gae
    return adv


def ppo_loss(logp: torch.Tensor, old_logp: torch.Tensor, adv: torch.Tensor, clip: float) -> torch.Tensor:
    """PPO's clipped surrogate (to minimise)."""
    ratio = (logp - old_logp).exp()
    return -torch.min(ratio * adv, ratio.clamp(1 - clip, 1 + clip) * adv).mean()


class Rollout:
    """One iteration's samples, step by step: observations [N, obs], actions [N, act],
    their log-probabilities, values and rewards [N], done flags [N] (the episode ended
    after this step); numpy arrays, or torch tensors kept where they are."""

    def __init__(self) -> None:
        self._steps: dict[str, list] = {k: [] for k in ROLLOUT_KEYS}

    def add(self, obs, act, logp, val, rew, done) -> None:
        done = done.float() if isinstance(done, torch.Tensor) else done.astype(np.float32)
        for k, v in zip(ROLLOUT_KEYS, (obs, act, logp, val, rew, done)):
            self._steps[k].append(v)

    def finish(self, last_val, gamma: float, lam: float) -> dict:
        """The stacked samples [S, N, ...] with GAE advantages ``adv`` and returns ``ret``
        (``last_val`` [N]: the values of the states after the last step)."""
        stack = torch.stack if isinstance(last_val, torch.Tensor) else np.stack
        data = {k: stack(v) for k, v in self._steps.items()}
        data["adv"] = advantages(data["rew"], data["val"], data["done"], last_val, gamma, lam)
        data["ret"] = data["adv"] + data["val"]
        return data


LR_BOUNDS = (1e-6, 1e-2)  # the adaptive step stays inside these
LR_FACTOR = 1.5


def adapt_lr(opt: torch.optim.Optimizer, kl: float, desired_kl: float) -> None:
    """The adaptive step of rsl_rl's PPO (leggedrobotics/rsl_rl): the optimiser's step divided
    by 1.5 when the policy moved more than twice ``desired_kl`` (KL from the collecting
    policy), multiplied by 1.5 when it moved less than half of it, within :data:`LR_BOUNDS`."""
    for group in opt.param_groups:
        lr = group["lr"]
        if kl > 2.0 * desired_kl:
            lr /= LR_FACTOR
        elif 0.0 < kl < 0.5 * desired_kl:
            lr *= LR_FACTOR
        group["lr"] = min(max(lr, LR_BOUNDS[0]), LR_BOUNDS[1])


def ppo_update(
    model: nn.Module,
    opt: torch.optim.Optimizer,
    data: dict,
    cfg: UpdateSettings,
    seed: int,
    actor: bool = True,
    update_norm: bool = True,
) -> None:
    """Update the observation normaliser with the rollout's observations (unless
    ``update_norm`` is false), then ``cfg.epochs`` passes of clipped PPO over minibatches
    (advantages normalised over the rollout; order drawn from a generator seeded with
    ``seed``). ``actor=False`` trains the critic alone (the value loss; the policy and its
    log standard deviation stay as they are). With ``cfg.desired_kl`` each minibatch's KL
    divergence from the collecting policy sets the next step (:func:`adapt_lr`), as in rsl_rl."""
    flat = {k: torch.as_tensor(v.reshape(-1, *v.shape[2:])) for k, v in data.items()}
    adaptive = actor and cfg.desired_kl is not None
    if adaptive:
        with torch.no_grad():  # the collecting policy: before the normaliser or any weight moves
            old = model.distribution(flat["obs"])
            old_mean, old_std = old.mean, old.stddev
    if update_norm:
        model.norm.update(flat["obs"])
    adv = (flat["adv"] - flat["adv"].mean()) / (flat["adv"].std() + 1e-8)
    count = flat["obs"].shape[0]
    gen = torch.Generator().manual_seed(seed)  # on the CPU: the same order whatever the device
    for _ in range(cfg.epochs):
        for idx in torch.randperm(count, generator=gen).to(adv.device).split(cfg.minibatch):
            vf = (model.value(flat["obs"][idx]) - flat["ret"][idx]).pow(2).mean()
            if actor:
                dist = model.distribution(flat["obs"][idx])
                logp = dist.log_prob(flat["act"][idx]).sum(-1)
                pg = ppo_loss(logp, flat["logp"][idx], adv[idx], cfg.clip)
                if adaptive:
                    with torch.no_grad():
                        before = torch.distributions.Normal(old_mean[idx], old_std[idx])
                        kl = torch.distributions.kl_divergence(before, dist).sum(-1).mean()
                    adapt_lr(opt, float(kl), cfg.desired_kl)
                loss = pg + cfg.value_coef * vf - cfg.entropy_coef * dist.entropy().sum(-1).mean()
            else:
                loss = cfg.value_coef * vf
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.max_grad_norm)
            opt.step()


class IterativeTrainer:
    """The imitators' training loop (:meth:`train`) over a subclass's ``config`` (``iterations``,
    ``num_envs``), ``model``, ``ckpt`` (``iteration``), ``episode_len`` (control steps of each
    environment's episode) and steps: ``_reset(ids)`` (the first state of environments ``ids``),
    ``collect(state) -> (samples, state, ended episodes' lengths, a figure of the iteration)``,
    ``_learn(samples, lengths, figure, start) -> log`` (the update and the iteration's log; ``start``:
    its ``time.perf_counter()``), ``_save(out)`` and ``_close()``."""

    def _stored(self, rollout: Rollout, finished: list[int], obs, act, logp, val, rew, nxt) -> Any:
        """One control step added to ``rollout``; the environments whose episode it ended restart
        (their lengths appended to ``finished``). Returns the state the next step starts from."""
        self.episode_len += 1
        rollout.add(obs, act, logp, val, rew, nxt.done)
        ended = np.flatnonzero(nxt.done)
        if ended.size:
            finished += self.episode_len[ended].tolist()
            nxt = self._reset(ended)
        return nxt

    def train(
        self,
        out: str | Path | None = None,
        progress: Callable[[Any], None] | None = None,
        save_every: int = 10,
        max_seconds: float | None = None,
    ) -> Any:
        """Run ``config.iterations`` iterations (or until ``max_seconds`` of wall time), each log
        handed to ``progress``, saving to ``out`` every ``save_every`` iterations (counted over
        earlier runs too) and at the end; returns the checkpoint."""
        began = time.perf_counter()
        step = self._reset(np.arange(self.config.num_envs))
        try:
            for _ in range(self.config.iterations):
                start = time.perf_counter()
                self.model.train()
                data, step, finished, figure = self.collect(step)
                log = self._learn(data, finished, figure, start)
                if progress:
                    progress(log)
                if out and log.iteration % save_every == 0:
                    self._save(out)
                if max_seconds is not None and time.perf_counter() - began >= max_seconds:
                    break
        finally:
            self._close()
        self.model.eval()
        if out:
            self._save(out)
        return self.ckpt
