"""A trainer fitted to one fixed batch: what the methods' training tests check first."""

from __future__ import annotations


def fixed_batch_losses(trainer, updates: int) -> tuple[dict, float, float]:
    """One batch collected by ``trainer`` from its environments, then ``updates + 1`` updates
    on it: (the batch, the first update's loss, the last one's)."""
    with trainer._open_env() as env:
        data, _ = trainer.collect(env)
    first = last = trainer.update(data)
    for _ in range(updates):
        last = trainer.update(data)
    return data, first, last
