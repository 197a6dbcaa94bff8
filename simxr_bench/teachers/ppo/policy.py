"""The PPO imitator's network and its checkpoint format.

Actor-critic MLP on PHC's 934-d observation (:mod:`simxr_bench.sim.features`)
with running observation normalisation; a Gaussian policy with a learned,
state-independent log standard deviation. Actions are in [-1, 1]-ish units;
:func:`pd_targets` turns them into PD targets: ``reference`` mode (default)
adds ``action_scale`` x action (rad) to the next reference frame's hinge
angles, ``absolute`` mode is PHC's pd = pi x action.

Checkpoints are the project's one format (:mod:`simxr_bench.checkpoint`, method
``ppo``): config (PolicyConfig as a dict), model (state dict, with the
observation normaliser), ``epoch`` = iterations done, history (one dict per
iteration).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from simxr_data.errors import InputError

from ...checkpoint import TrainingCheckpoint, checkpoint_file, load_checkpoint, save_checkpoint
from ...layers import RunningNorm, mlp
from ...sim.features import OBS_DIM
from ...sim.hinges import NUM_HINGES

METHOD = "ppo"


@dataclass(frozen=True)
class PolicyConfig:
    obs_dim: int = OBS_DIM
    act_dim: int = NUM_HINGES
    hidden: tuple[int, ...] = (512, 256)
    action_mode: str = "reference"  # "reference" | "absolute"
    action_scale: float = 0.5  # rad per action unit in reference mode (pi in absolute mode)
    init_log_std: float = -1.6

    def __post_init__(self) -> None:
        if self.action_mode not in ("reference", "absolute"):
            raise ValueError(f"action_mode must be 'reference' or 'absolute', got {self.action_mode!r}")


class ActorCritic(nn.Module):
    def __init__(self, config: PolicyConfig = PolicyConfig()):
        super().__init__()
        self.config = config
        self.norm = RunningNorm(config.obs_dim)
        self.actor = mlp([config.obs_dim, *config.hidden, config.act_dim])
        self.critic = mlp([config.obs_dim, *config.hidden, 1])
        self.log_std = nn.Parameter(torch.full((config.act_dim,), config.init_log_std))
        with torch.no_grad():  # start near the reference: small initial actions
            self.actor[-1].weight.mul_(0.01)
            self.actor[-1].bias.zero_()

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Normal:
        mean = self.actor(self.norm(obs))
        return torch.distributions.Normal(mean, self.log_std.exp().expand_as(mean))

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        return self.critic(self.norm(obs)).squeeze(-1)

    @torch.no_grad()
    def act_tensor(
        self, obs: torch.Tensor, deterministic: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(actions, log-probabilities, values) for observations [B, obs_dim] (float32 tensors
        on the model's device)."""
        dist = self.distribution(obs)
        a = dist.mean if deterministic else dist.sample()
        return a, dist.log_prob(a).sum(-1), self.value(obs)

    def act(self, obs: np.ndarray, deterministic: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`act_tensor` of numpy observations [B, obs_dim], as numpy arrays."""
        out = self.act_tensor(torch.as_tensor(obs, dtype=torch.float32), deterministic)
        return tuple(t.numpy() for t in out)


def pd_targets(config: PolicyConfig, actions, ref_plan_qpos):
    """PD targets [..., 69] (rad) of actions [..., 69] given the next reference plan qpos [..., 76]
    (numpy arrays or torch tensors, the result of the same kind)."""
    if config.action_mode == "absolute":
        return np.pi * actions
    return ref_plan_qpos[..., 7:] + config.action_scale * actions


@dataclass
class Checkpoint:
    config: PolicyConfig
    model: ActorCritic
    iteration: int = 0
    history: list[dict] = field(default_factory=list)

    def save(self, path: str | Path) -> Path:
        return save_checkpoint(
            path,
            TrainingCheckpoint(
                method=METHOD,
                config=asdict(self.config),
                model=self.model.state_dict(),
                epoch=self.iteration,
                history=self.history,
            ),
        )

    @classmethod
    def load(cls, path: str | Path) -> Checkpoint:
        ckpt = load_checkpoint(path, METHOD)
        try:
            cfg = dict(ckpt.config)
            cfg["hidden"] = tuple(cfg["hidden"])
            config = PolicyConfig(**cfg)
            model = ActorCritic(config)
            model.load_state_dict(ckpt.model)
        except (KeyError, RuntimeError, TypeError, ValueError) as exc:  # weights or settings of another version
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise InputError(checkpoint_file(path), f"does not fit this toolkit's PPO imitator: {first}") from None
        model.eval()
        return cls(config, model, ckpt.epoch, list(ckpt.history))
