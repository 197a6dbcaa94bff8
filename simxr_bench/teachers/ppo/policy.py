"""The PPO imitator's network and its checkpoint format.

Actor-critic MLP on PHC's 934-d observation (:mod:`simxr_bench.sim.features`)
with running observation normalisation; a Gaussian policy with a learned,
state-independent log standard deviation. Actions are in [-1, 1]-ish units;
:func:`pd_targets` turns them into PD targets: ``reference`` mode (default)
adds ``action_scale`` x action (rad) to the next reference frame's hinge
angles, ``absolute`` mode is PHC's pd = pi x action.

Checkpoint (``torch.save`` of a dict, format :data:`CHECKPOINT_VERSION`)::

    version, config (PolicyConfig as a dict), model (state dict),
    obs_mean, obs_var, obs_count, iteration, history (list of per-iteration dicts)
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from simxr_data.errors import InputError

from ...layers import RunningNorm, mlp
from ...sim.features import OBS_DIM
from ...sim.hinges import NUM_HINGES

CHECKPOINT_VERSION = 1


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
    def act(self, obs: np.ndarray, deterministic: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(actions, log-probabilities, values) for observations [B, obs_dim]."""
        o = torch.as_tensor(obs, dtype=torch.float32)
        dist = self.distribution(o)
        a = dist.mean if deterministic else dist.sample()
        return a.numpy(), dist.log_prob(a).sum(-1).numpy(), self.value(o).numpy()


def pd_targets(config: PolicyConfig, actions: np.ndarray, ref_plan_qpos: np.ndarray) -> np.ndarray:
    """PD targets [..., 69] (rad) of actions [..., 69] given the next reference plan qpos [..., 76]."""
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
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp")
        torch.save({"version": CHECKPOINT_VERSION, "config": asdict(self.config), "model": self.model.state_dict(),
                    "iteration": self.iteration, "history": self.history}, tmp)  # fmt: skip
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Checkpoint:
        path = Path(path)
        if not path.exists():
            raise InputError(path, "checkpoint not found")
        try:
            data = torch.load(path, map_location="cpu", weights_only=False)
        except Exception as exc:  # noqa: BLE001 - torch.load raises many types for a bad file
            raise InputError(path, f"cannot read checkpoint: {exc}") from None
        if not isinstance(data, dict) or "config" not in data or "model" not in data:
            raise InputError(path, "not a simxr PPO imitator checkpoint")
        if int(data.get("version", 0)) > CHECKPOINT_VERSION:
            raise InputError(path, f"checkpoint version {data['version']} is newer than this toolkit's")
        cfg = dict(data["config"])
        cfg["hidden"] = tuple(cfg["hidden"])
        config = PolicyConfig(**cfg)
        model = ActorCritic(config)
        model.load_state_dict(data["model"])
        model.eval()
        return cls(config, model, int(data.get("iteration", 0)), list(data.get("history", [])))
