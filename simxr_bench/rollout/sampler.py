"""Which training sequence an episode starts on: uniform, or PHC's hard-negative mining.

PHC (``update_soft_sampling_weight``): after each evaluation of every training
sequence, each failed sequence's failure count grows by one, and sequences are
drawn in proportion to their counts, so sequences that never failed are not
drawn while any has; when none has ever failed, the draw is uniform.
``uniform_share`` mixes in a uniform draw (0: PHC's rule): a residual correction
over a working controller must not forget the sequences that already pass.
"""

from __future__ import annotations

import numpy as np


class SequenceSampler:
    """Draws sequence indices; ``hard_negatives`` turns the mining on; ``uniform_share``
    of the probability stays uniform while it is on (module doc)."""

    def __init__(self, sequences: list[str], hard_negatives: bool = True, uniform_share: float = 0.0):
        if not sequences:
            raise ValueError("no training sequences")
        if not 0.0 <= uniform_share <= 1.0:
            raise ValueError(f"uniform_share must be in [0, 1], got {uniform_share}")
        self.sequences = list(sequences)
        self.hard_negatives = hard_negatives
        self.uniform_share = uniform_share
        self.failures = np.zeros(len(sequences), dtype=np.int64)

    def update(self, failed: list[str]) -> None:
        """Record one evaluation's failed sequences."""
        index = {s: i for i, s in enumerate(self.sequences)}
        for name in failed:
            self.failures[index[name]] += 1

    def probabilities(self) -> np.ndarray:
        total = self.failures.sum()
        uniform = np.full(len(self.sequences), 1.0 / len(self.sequences))
        if not self.hard_negatives or total == 0:
            return uniform
        return self.uniform_share * uniform + (1.0 - self.uniform_share) * self.failures / total

    def draw(self, rng: np.random.Generator) -> str:
        p = self.probabilities()
        return self.sequences[
            int(np.searchsorted(np.cumsum(p), rng.random() * p.sum(), side="right").clip(0, len(p) - 1))
        ]

    def state_dict(self) -> dict:
        return {"sequences": self.sequences, "failures": self.failures.tolist(), "hard_negatives": self.hard_negatives}

    def load_state_dict(self, state: dict) -> None:
        if list(state["sequences"]) != self.sequences:
            raise ValueError("the checkpoint's sampler holds other training sequences")
        self.failures = np.asarray(state["failures"], dtype=np.int64)
