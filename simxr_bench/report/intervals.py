"""95 % bootstrap intervals over test sequences (and seeds), and paired comparisons.

Every figure of the report is a frame-weighted mean over sequences (Succ: the
share of successful sequences). An evaluation file keeps, per sequence, the sum
and the count of each metric's per-frame values (``episodes[i]["errors"]``,
:func:`simxr_bench.metrics.error_sums`), so a bootstrap can re-pool them:

* :func:`interval`: the percentile bootstrap of one row. Each resample draws
  the test sequences with replacement (the same draw for every seed of the
  row) and, where the row has several seeds, the seeds with replacement too;
  the statistic is the mean over the drawn seeds of each seed's pooled figure.
* :func:`paired_difference`: the same for the difference of two rows on the
  same test sequences: one draw of sequences serves both rows (a paired
  bootstrap), the seeds of each row are drawn on their own.

Both use ``resamples`` draws from a generator seeded by ``seed``, so a report
is the same every time it is written.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEVEL = 0.95
RESAMPLES = 2000


@dataclass(frozen=True)
class Estimate:
    """A figure and its interval (``low``, ``high``; None where it cannot be computed)."""

    value: float
    low: float | None = None
    high: float | None = None

    def scaled(self, factor: float) -> Estimate:
        return Estimate(
            self.value * factor,
            None if self.low is None else self.low * factor,
            None if self.high is None else self.high * factor,
        )

    def negated(self) -> Estimate:
        """The estimate of minus the figure (the interval's ends swapped)."""
        return Estimate(-self.value, None if self.high is None else -self.high, None if self.low is None else -self.low)

    @property
    def half_width(self) -> float | None:
        return None if self.low is None or self.high is None else 0.5 * (self.high - self.low)


@dataclass(frozen=True)
class SequenceScores:
    """One evaluation's per-sequence pieces of one statistic: ``sums`` [S] and ``counts`` [S]
    over the sequences ``names`` (sorted)."""

    names: tuple[str, ...]
    sums: np.ndarray
    counts: np.ndarray

    @property
    def value(self) -> float:
        total = self.counts.sum()
        return float(self.sums.sum() / total) if total > 0 else float("nan")

    def on(self, names: tuple[str, ...]) -> SequenceScores:
        """The same scores in the order of ``names`` (which must all be present)."""
        where = {n: i for i, n in enumerate(self.names)}
        idx = np.array([where[n] for n in names], dtype=np.int64)
        return SequenceScores(tuple(names), self.sums[idx], self.counts[idx])


def _pooled(runs: list[SequenceScores], draws: np.ndarray) -> np.ndarray:
    """[K, B]: each run's pooled figure on each resample of sequences ``draws`` [B, S]."""
    sums = np.stack([r.sums for r in runs])[:, draws].sum(-1)
    counts = np.stack([r.counts for r in runs])[:, draws].sum(-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums / counts


def _over_seeds(per_run: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """[B]: the mean over a resample of the K seeds (rows of ``per_run`` [K, B]) per draw."""
    k, b = per_run.shape
    if k == 1:
        return per_run[0]
    picks = rng.integers(0, k, size=(b, k))
    return np.take_along_axis(per_run.T, picks, axis=1).mean(axis=1)


def _aligned(runs: list[SequenceScores]) -> list[SequenceScores]:
    names = runs[0].names
    if any(set(r.names) != set(names) for r in runs):
        raise ValueError("the seeds of a row were evaluated on different sequences")
    return [r.on(names) for r in runs]


def _interval(samples: np.ndarray, value: float, level: float) -> Estimate:
    samples = samples[np.isfinite(samples)]
    if not samples.size:
        return Estimate(value)
    tail = 100 * (1 - level) / 2
    low, high = np.percentile(samples, [tail, 100 - tail])
    return Estimate(value, float(low), float(high))


def interval(runs: list[SequenceScores], resamples: int = RESAMPLES, seed: int = 0, level: float = LEVEL) -> Estimate:
    """The mean over seeds (``runs``, one per seed, on the same sequences) of the pooled figure,
    with its percentile bootstrap interval (module doc)."""
    runs = _aligned(runs)
    value = float(np.mean([r.value for r in runs]))
    s = len(runs[0].names)
    if s < 2:
        return Estimate(value)
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, s, size=(resamples, s))
    return _interval(_over_seeds(_pooled(runs, draws), rng), value, level)


def paired_difference(
    a: list[SequenceScores],
    b: list[SequenceScores],
    resamples: int = RESAMPLES,
    seed: int = 0,
    level: float = LEVEL,
) -> Estimate:
    """Row ``a`` minus row ``b`` (each a list of seeds) on the sequences both were evaluated
    on, with the paired bootstrap interval (module doc). Raises ValueError when they share
    fewer than two sequences."""
    a, b = _aligned(a), _aligned(b)
    names = tuple(n for n in a[0].names if n in set(b[0].names))
    if len(names) < 2:
        raise ValueError("the two rows share fewer than two test sequences")
    a, b = [r.on(names) for r in a], [r.on(names) for r in b]
    value = float(np.mean([r.value for r in a]) - np.mean([r.value for r in b]))
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(names), size=(resamples, len(names)))
    diff = _over_seeds(_pooled(a, draws), rng) - _over_seeds(_pooled(b, draws), rng)
    return _interval(diff, value, level)


def verdict(advantage: Estimate, margin: float = 0.0) -> str:
    """``found`` where the interval of the first row's advantage lies above ``margin``,
    ``reversed`` where it lies below 0, else ``not resolved`` (also with no interval)."""
    if advantage.low is None or advantage.high is None:
        return "not resolved"
    if advantage.low > margin:
        return "found"
    if advantage.high < 0:
        return "reversed"
    return "not resolved"
