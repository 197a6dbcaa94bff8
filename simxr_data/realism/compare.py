"""Synthetic against real: per statistic, where the real frames fall in the synthetic distribution.

Every image of each side gives one value per statistic (:mod:`.stats`). For each real
source and statistic: the real 5th / 50th / 95th percentiles, the synthetic ones, the
percentile ranks of the real 5th and 95th among the synthetic values, and a verdict
against the synthetic frames' central 95 % (:data:`SYNTHETIC_RANGE`):

* ``covered``: the real 5th-95th range lies inside it;
* ``below`` / ``above``: the real 5th percentile lies under it / the real 95th over it;
* ``wider``: both (the real frames spread past both ends).

Images whose statistic is undefined (e.g. no usable pixel for the noise) are left out of
that statistic. The result is a :class:`RealismReport`; ``to_dict`` is the JSON
``simxr-data realism`` writes (format :data:`FORMAT`), which ``simxr-bench report`` reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .sources import ImageSource
from .stats import GRADIENT_EDGES, PROFILE_EDGES, STATISTICS, FrameStats, frame_stats

FORMAT, VERSION = "simxr-realism", 1
REAL_RANGE = (5.0, 95.0)
SYNTHETIC_RANGE = (2.5, 97.5)
VERDICTS = ("covered", "below", "above", "wider")


@dataclass(frozen=True)
class SideStats:
    """Every image's statistics of one source: ``values`` key -> [N] (NaN where undefined),
    ``cameras`` [N] the camera label of each image, ``profiles`` [N, bins], ``gradient`` [N, bins]."""

    name: str
    kind: str
    cameras: tuple[str, ...]
    values: dict[str, np.ndarray]
    profiles: np.ndarray
    gradient: np.ndarray

    @property
    def count(self) -> int:
        return len(self.cameras)


def side_stats(source: ImageSource) -> SideStats:
    """The statistics of every image of ``source``."""
    per: list[FrameStats] = []
    labels: list[str] = []
    for cam in source.cameras:
        for image in cam.images:
            per.append(frame_stats(image, cam.geometry))
            labels.append(cam.label)
    values = {k: np.array([f.values[k] for f in per], np.float64) for k in STATISTICS}
    profiles = np.array([f.profile for f in per], np.float64).reshape(len(per), len(PROFILE_EDGES) - 1)
    gradient = np.array([f.gradient_histogram for f in per], np.float64).reshape(len(per), len(GRADIENT_EDGES) - 1)
    return SideStats(source.name, source.kind, tuple(labels), values, profiles, gradient)


@dataclass(frozen=True)
class StatisticRow:
    """One statistic of one real source against the synthetic frames (module doc)."""

    key: str
    label: str
    unit: str
    real: tuple[float, float, float]
    synthetic: tuple[float, float, float]
    synthetic_range: tuple[float, float]
    real_ranks: tuple[float, float]
    verdict: str


def _finite(values: np.ndarray) -> np.ndarray:
    return values[np.isfinite(values)]


def verdict(real: np.ndarray, synthetic: np.ndarray) -> str:
    """The verdict (module doc) of real values against synthetic ones (finite values)."""
    lo, hi = np.percentile(synthetic, SYNTHETIC_RANGE)
    r_lo, r_hi = np.percentile(real, REAL_RANGE)
    below, above = r_lo < lo, r_hi > hi
    return "wider" if below and above else "below" if below else "above" if above else "covered"


def _rank(value: float, synthetic: np.ndarray) -> float:
    """Percentage of synthetic values at or below ``value``."""
    return float(100.0 * np.mean(synthetic <= value))


def compare_statistic(key: str, real: np.ndarray, synthetic: np.ndarray) -> StatisticRow:
    label, unit = STATISTICS[key]
    r, s = _finite(real), _finite(synthetic)
    nan3 = (math.nan, math.nan, math.nan)
    if r.size == 0 or s.size == 0:
        return StatisticRow(key, label, unit, nan3, nan3, (math.nan, math.nan), (math.nan, math.nan), "undefined")
    rp = tuple(float(v) for v in np.percentile(r, (REAL_RANGE[0], 50.0, REAL_RANGE[1])))
    sp = tuple(float(v) for v in np.percentile(s, (REAL_RANGE[0], 50.0, REAL_RANGE[1])))
    sr = tuple(float(v) for v in np.percentile(s, SYNTHETIC_RANGE))
    ranks = (_rank(rp[0], s), _rank(rp[2], s))
    return StatisticRow(key, label, unit, rp, sp, sr, ranks, verdict(r, s))  # type: ignore[arg-type]


@dataclass(frozen=True)
class SourceComparison:
    """One real source against the synthetic frames: a row per statistic."""

    name: str
    kind: str
    images: int
    rows: tuple[StatisticRow, ...]

    @property
    def covered(self) -> bool:
        return all(r.verdict == "covered" for r in self.rows)


@dataclass(frozen=True)
class RealismReport:
    """The whole comparison: the synthetic dataset's statistics, each real source's and the rows."""

    dataset: str
    synthetic: SideStats
    real: tuple[SideStats, ...]
    comparisons: tuple[SourceComparison, ...]
    command: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        def side(s: SideStats) -> dict[str, Any]:
            return {
                "name": s.name,
                "kind": s.kind,
                "images": s.count,
                "cameras": list(s.cameras),
                "values": {k: [_num(v) for v in vals] for k, vals in s.values.items()},
                "profile_median": [_num(v) for v in np.nanmedian(s.profiles, axis=0)] if s.count else [],
                "gradient_histogram_mean": [_num(v) for v in s.gradient.mean(axis=0)] if s.count else [],
            }

        return {
            "format": FORMAT,
            "version": VERSION,
            "dataset": self.dataset,
            "command": list(self.command),
            "statistics": {k: {"label": lab, "unit": u} for k, (lab, u) in STATISTICS.items()},
            "real_range_percentiles": list(REAL_RANGE),
            "synthetic_range_percentiles": list(SYNTHETIC_RANGE),
            "profile_edges": [float(v) for v in PROFILE_EDGES],
            "gradient_edges": [_num(v) for v in GRADIENT_EDGES],
            "synthetic": side(self.synthetic),
            "real": [side(s) for s in self.real],
            "comparisons": [
                {
                    "name": c.name,
                    "kind": c.kind,
                    "images": c.images,
                    "covered": c.covered,
                    "rows": [
                        {
                            "key": r.key,
                            "label": r.label,
                            "unit": r.unit,
                            "real_p5_p50_p95": [_num(v) for v in r.real],
                            "synthetic_p5_p50_p95": [_num(v) for v in r.synthetic],
                            "synthetic_range": [_num(v) for v in r.synthetic_range],
                            "real_p5_p95_rank_in_synthetic_pct": [_num(v) for v in r.real_ranks],
                            "verdict": r.verdict,
                        }
                        for r in c.rows
                    ],
                }
                for c in self.comparisons
            ],
        }


def _num(v: float) -> float | None:
    """JSON-safe: NaN and infinities become null."""
    v = float(v)
    return v if math.isfinite(v) else None


def compare_sides(dataset: str, synthetic: SideStats, real: list[SideStats], command=()) -> RealismReport:
    comparisons = tuple(
        SourceComparison(
            r.name, r.kind, r.count, tuple(compare_statistic(k, r.values[k], synthetic.values[k]) for k in STATISTICS)
        )
        for r in real
    )
    return RealismReport(dataset, synthetic, tuple(real), comparisons, tuple(command))


def _fmt(v: float, unit: str) -> str:
    if not math.isfinite(v):
        return "-"
    return f"{v:.4f}" if unit == "share" else f"{v:.2f}"


def format_table(report: RealismReport) -> str:
    """The console table: per real source, per statistic, real and synthetic 5/50/95th
    percentiles, the real 5th and 95th percentiles' ranks among the synthetic frames, the verdict."""
    lines = [f"synthetic: {report.dataset} ({report.synthetic.count} images)"]
    head = ("statistic", "real p5 / p50 / p95", "synthetic p5 / p50 / p95", "real p5, p95 rank", "verdict")
    for c in report.comparisons:
        rows = [head]
        for r in c.rows:
            rows.append(
                (
                    f"{r.label} ({r.unit})",
                    " / ".join(_fmt(v, r.unit) for v in r.real),
                    " / ".join(_fmt(v, r.unit) for v in r.synthetic),
                    " , ".join("-" if not math.isfinite(v) else f"{v:.1f}%" for v in r.real_ranks),
                    r.verdict,
                )
            )
        widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
        lines += ["", f"real: {c.name} ({c.kind}, {c.images} images)"]
        lines += ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in rows]
        verdicts = [r.verdict for r in c.rows]
        lines.append(f"covered: {verdicts.count('covered')} of {len(verdicts)} statistics")
    return "\n".join(lines)
