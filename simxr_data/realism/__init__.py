"""Synthetic against real: image statistics of renders and real headset frames (docs/realism.md)."""
