"""The residual imitator: learned corrections over the tracking controller, trained by PPO."""
