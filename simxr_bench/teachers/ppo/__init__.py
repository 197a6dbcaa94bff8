"""The PPO imitator: policy and checkpoints, reward, trainer, Imitator wrapper."""
