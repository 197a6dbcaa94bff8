"""Imitators: the Imitator interface, the default tracking teacher, the PPO imitator."""
