"""The residual imitator's network and how its outputs change the tracking controller's action.

The network is the PPO imitator's actor-critic (:class:`~simxr_bench.teachers.ppo.policy.ActorCritic`:
running observation normaliser, MLP actor and critic, Gaussian policy with a learned
state-independent log standard deviation) with the actor's last layer set to zero, so
that at the start its mean output is exactly 0 for every observation: no correction, the
residual bound unchanged, i.e. the tracking controller's action to the bit.

Outputs ``a`` [..., act_dim] (:class:`~.config.ResidualConfig`):

* :func:`corrected_targets`: PD targets (rad) = the controller's + ``action_scale`` x a[..., :69];
* :func:`bound_scale`: the factor in [0, 1] on the controller's residual force and torque
  bounds, ``clip(1 - a[..., 69], 0, 1)`` with ``learn_residual_scale``, else 1.
"""

from __future__ import annotations

import numpy as np
import torch

from ...sim.hinges import NUM_HINGES
from ..ppo.policy import ActorCritic, PolicyConfig
from .config import ResidualConfig


def residual_network(config: ResidualConfig) -> ActorCritic:
    """A fresh network: the PPO imitator's shape for ``config``, the actor's last layer zero."""
    net = ActorCritic(
        PolicyConfig(
            obs_dim=config.obs_dim, act_dim=config.act_dim, hidden=config.hidden, init_log_std=config.init_log_std
        )
    )
    with torch.no_grad():
        net.actor[-1].weight.zero_()
        net.actor[-1].bias.zero_()
    return net


@torch.no_grad()
def mean_outputs(net: ActorCritic, obs: np.ndarray) -> np.ndarray:
    """The policy's mean outputs [N, act_dim] for observations [N, obs_dim] (float32): the
    actor alone, without the critic and log-probabilities of ``ActorCritic.act`` (the same
    numbers as its deterministic actions)."""
    return net.actor(net.norm(torch.as_tensor(obs))).numpy()


def corrected_targets(config: ResidualConfig, controller_targets: np.ndarray, outputs: np.ndarray) -> np.ndarray:
    """PD targets [..., 69] (rad): the controller's [..., 69] plus the scaled corrections."""
    return controller_targets + config.action_scale * np.asarray(outputs, dtype=np.float64)[..., :NUM_HINGES]


def bound_scale(config: ResidualConfig, outputs: np.ndarray) -> np.ndarray:
    """Factor [...] in [0, 1] on the controller's residual bounds (1 without ``learn_residual_scale``)."""
    outputs = np.asarray(outputs, dtype=np.float64)
    if not config.learn_residual_scale:
        return np.ones(outputs.shape[:-1])
    return np.clip(1.0 - outputs[..., NUM_HINGES], 0.0, 1.0)
