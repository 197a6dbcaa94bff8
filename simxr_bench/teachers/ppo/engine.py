"""The PPO imitator's trainer for ``PPOConfig.engine``: :class:`~.trainer.PPOTrainer` on MuJoCo C
worker processes, or :class:`~.warp_trainer.WarpPPOTrainer` on MuJoCo Warp (the same loop, every
tensor on the simulation's device)."""

from __future__ import annotations

from simxr_data.motion import MotionClip

from .policy import Checkpoint, PolicyConfig
from .trainer import PPOConfig, PPOTrainer
from .warp_trainer import WarpPPOTrainer

__all__ = ["PPOConfig", "ppo_trainer"]


def ppo_trainer(
    clips: dict[str, MotionClip],
    config: PPOConfig | None = None,
    policy: PolicyConfig | None = None,
    checkpoint: Checkpoint | None = None,
) -> PPOTrainer:
    """The trainer of ``config.engine`` (default :class:`PPOConfig`: MuJoCo C)."""
    config = config or PPOConfig()
    if config.engine == "warp":
        return WarpPPOTrainer(clips, config, policy, checkpoint)
    return PPOTrainer(clips, config, policy, checkpoint)
