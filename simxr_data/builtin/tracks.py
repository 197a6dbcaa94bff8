"""Smooth time curves for the generator: keyframe tracks and envelopes.

Every curve here has zero velocity and acceleration at its keyframes
(quintic "minimum-jerk" blends), so concatenated pieces stay C2-smooth.
"""

from __future__ import annotations

import numpy as np


def smoothstep5(s: np.ndarray) -> np.ndarray:
    """Quintic 0->1 blend on [0, 1] with zero first and second derivatives at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def keyframes(t: np.ndarray, times: list[float], values: list) -> np.ndarray:
    """Evaluate a keyframe track at times ``t`` [T]: held before the first and after
    the last key, minimum-jerk blends between keys. Values may be arrays."""
    vals = np.asarray(values, dtype=np.float64)
    out = np.empty((len(t),) + vals.shape[1:])
    out[:] = vals[0]
    for i in range(len(times) - 1):
        t0, t1 = times[i], times[i + 1]
        if t1 <= t0:
            continue
        s = smoothstep5((t - t0) / (t1 - t0))
        inside = t >= t0
        blend = vals[i] + (vals[i + 1] - vals[i]) * s.reshape(-1, *([1] * (vals.ndim - 1)))
        out[inside] = blend[inside]
    return out


def ramp_envelope(t: np.ndarray, start: float, stop: float, ramp: float) -> np.ndarray:
    """0 before ``start``, smooth rise over ``ramp`` s, 1, smooth fall to 0 at ``stop``."""
    up = smoothstep5((t - start) / ramp)
    down = 1.0 - smoothstep5((t - (stop - ramp)) / ramp)
    return np.minimum(up, down)


def integrate(t: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """Trapezoidal cumulative integral of ``rate`` [T, ...] over ``t`` [T], starting at 0."""
    dt = np.diff(t).reshape(-1, *([1] * (rate.ndim - 1)))
    steps = 0.5 * (rate[1:] + rate[:-1]) * dt
    return np.concatenate([np.zeros((1,) + rate.shape[1:]), np.cumsum(steps, axis=0)], axis=0)
