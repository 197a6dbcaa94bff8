"""The noise of real Aria SLAM frames against signal level, at the 640x480 sensor size.

The measurement behind the ``aria-slam`` sensor model's noise ranges
(:data:`simxr_data.randomize.sensor.ARIA_SLAM`, docs/results/realism/): per VRS file, every
SLAM image's Laplacian residual (Immerkaer's kernel, as :func:`simxr_data.realism.stats.noise_estimate`)
over its valid, unclipped pixels, binned by the local 3x3 mean, the robust noise std per bin
(1.4826 median / 6), and the least-squares line variance = slope x level + intercept over the
bins below 80 DN (the brighter bins hold more texture than noise). ``slope`` is the conversion
gain (DN per DN of signal, = 255 gain / full well in the sensor model), ``sqrt(intercept)``
the read noise (DN) with the 8-bit rounding's 1/12 DN^2 taken out.

usage: python scripts/aria_photon_transfer.py RECORDING.vrs [...]
"""

from __future__ import annotations

import sys

import cv2
import numpy as np

from simxr_data.adt.vrs import open_slam_vrs
from simxr_data.realism.stats import LAPLACIAN, MAD_TO_STD, geometry_of, grouped_median_abs

BINS = ((5, 15), (15, 30), (30, 50), (50, 80), (80, 120), (120, 170), (170, 250))
FIT_BELOW = 80


def photon_transfer(path: str) -> list[tuple[float, int, float]]:
    """(bin centre DN, pixels, noise std DN) per :data:`BINS` bin with enough pixels."""
    rec = open_slam_vrs(path)
    residual, level = [], []
    for label in rec.labels:
        valid = geometry_of(rec.rig.camera(label).camera).valid
        for i in range(len(rec.t_ns)):
            image = rec.image(label, i)
            f = cv2.filter2D(image.astype(np.float32), -1, LAPLACIAN, borderType=cv2.BORDER_REFLECT)
            mean = cv2.blur(image.astype(np.float32), (3, 3))
            usable = (valid & (image > 0) & (image < 255)).astype(np.uint8)
            ok = cv2.erode(usable, np.ones((3, 3), np.uint8), borderValue=0) > 0
            residual.append(f[ok])
            level.append(mean[ok])
    res, lev = np.concatenate(residual), np.concatenate(level)
    out = []
    for lo, hi in BINS:
        sel = (lev >= lo) & (lev < hi)
        if sel.sum() >= 1000:
            out.append((float(lev[sel].mean()), int(sel.sum()), MAD_TO_STD * grouped_median_abs(res[sel]) / 6.0))
    return out


def main(paths: list[str]) -> None:
    for path in paths:
        rows = photon_transfer(path)
        print(path)
        for centre, n, std in rows:
            print(f"  level {centre:6.1f} DN  pixels {n:8d}  noise {std:.3f} DN")
        fit = [(c, s**2 - 1 / 12) for c, _, s in rows if c < FIT_BELOW]
        slope, intercept = np.polyfit([c for c, _ in fit], [v for _, v in fit], 1)
        print(f"  variance = {slope:.4f} x level {intercept:+.3f} DN^2 (below {FIT_BELOW} DN, rounding removed)")


if __name__ == "__main__":
    main(sys.argv[1:])
