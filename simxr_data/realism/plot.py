"""The comparison's figure: every statistic's synthetic distribution with the real ones over it.

One panel per scalar statistic (histogram of the synthetic images, each real source's
values as ticks and its 5th-95th percentile band), then the radial profile (median per
bin; the synthetic 5th-95th band) and the mean gradient-magnitude histogram.
"""

from __future__ import annotations

import io
import itertools

import numpy as np

from .compare import REAL_RANGE, RealismReport
from .stats import GRADIENT_EDGES, PROFILE_EDGES, STATISTICS

COLOURS = ("tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown")


def realism_png(report: RealismReport) -> bytes:
    """The figure as PNG bytes (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(STATISTICS)
    cols = 4
    rows = -(-(len(keys) + 2) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.8 * rows))
    axes = axes.ravel()
    syn = report.synthetic
    for ax, key in zip(axes, keys):
        label, unit = STATISTICS[key]
        s = syn.values[key][np.isfinite(syn.values[key])]
        reals = [(r.name, r.values[key][np.isfinite(r.values[key])]) for r in report.real]
        every = np.concatenate([s, *(v for _, v in reals)]) if s.size or reals else np.zeros(1)
        lo, hi = (float(every.min()), float(every.max())) if every.size else (0.0, 1.0)
        bins = np.linspace(lo, hi if hi > lo else lo + 1e-6, 30)
        if s.size:
            ax.hist(s, bins=bins, color="tab:blue", alpha=0.6, label=f"synthetic ({s.size})")
        for (name, v), colour in zip(reals, COLOURS):
            if v.size:
                p_lo, p_hi = np.percentile(v, REAL_RANGE)
                ax.axvspan(p_lo, p_hi if p_hi > p_lo else p_lo + 1e-9, color=colour, alpha=0.2)
                ax.plot(v, np.zeros_like(v), "|", color=colour, markersize=14, label=f"{_short(name)} ({v.size})")
        ax.set_title(f"{label} ({unit})", fontsize=9)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7)
    centres = 0.5 * (PROFILE_EDGES[:-1] + PROFILE_EDGES[1:])
    ax = axes[len(keys)]
    if syn.count:
        band = np.nanpercentile(syn.profiles, REAL_RANGE, axis=0)
        ax.fill_between(centres, band[0], band[1], color="tab:blue", alpha=0.25)
        ax.plot(centres, np.nanmedian(syn.profiles, axis=0), color="tab:blue", label="synthetic")
    for r, colour in zip(report.real, COLOURS):
        if r.count:
            ax.plot(centres, np.nanmedian(r.profiles, axis=0), color=colour, label=_short(r.name))
    ax.set_title("radial profile (mean / centre) against r / valid radius", fontsize=9)
    ax.tick_params(labelsize=7)
    ax = axes[len(keys) + 1]
    x = np.arange(len(GRADIENT_EDGES) - 1)
    width = 0.8 / (1 + len(report.real))
    for i, (side, colour) in enumerate(zip((syn, *report.real), ("tab:blue", *COLOURS))):
        if side.count:
            ax.bar(x + i * width, side.gradient.mean(axis=0), width, color=colour)
    names = [f"{a:g}-{b:g}" for a, b in itertools.pairwise(GRADIENT_EDGES)]
    ax.set_xticks(x + 0.4 - width / 2, names, rotation=45, fontsize=6)
    ax.set_title("gradient magnitude (DN/px): share of pixels", fontsize=9)
    ax.tick_params(labelsize=7)
    for ax in axes[len(keys) + 2 :]:
        ax.axis("off")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    plt.close(fig)
    return buf.getvalue()


def _short(name: str) -> str:
    return name if len(name) <= 28 else "..." + name[-25:]
