"""The renderer's light fall-off worked by hand, in float64, for tests to check the code against."""

from __future__ import annotations

import numpy as np


def light_at(light, point: np.ndarray) -> tuple[np.ndarray, float]:
    """The unit vector from ``point`` to ``light`` and the light's attenuation there: 1 for a
    directional light, 1 / max(d^2, 1e-4) for point and spot lights, spots also by
    smoothstep(cos outer, cos inner, cos angle) (render/shading.py, render/room_rays.py)."""
    if light.kind == "directional":
        return -np.array(light.direction, float), 1.0
    d = np.array(light.position, float) - point
    d2 = max(d @ d, 1e-4)
    to_light, scale = d / np.sqrt(d2), 1.0 / d2
    if light.kind == "spot":
        lo, hi = np.cos(light.cone[1]), np.cos(light.cone[0])
        t = np.clip((-to_light @ np.array(light.direction) - lo) / (hi - lo), 0, 1)
        scale *= t * t * (3 - 2 * t)
    return to_light, scale
