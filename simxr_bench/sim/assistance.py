"""How much the bounded residual wrench helped: the assistance a table row states.

The toolkit's teachers and most of its students may push the Pelvis with a
residual generalised force (SimXR's residual force, as in PHC's residual force
control option; the paper's PHC teacher uses none). Its bound is set in body
weights: the force at most ``bound`` x m g, the torque at most ``bound`` x m g
x 1 m. The share of one step is the larger of the two as a fraction of body
weight, so a step at the bound has share ``bound`` and a step with no residual 0.

:func:`summarize` pools the shares of every evaluated step of every sequence
into the mean and the 95th percentile that the report puts beside each row.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np


def wrench_share(residual: np.ndarray | None, body_weight) -> np.ndarray:
    """Per step: max(|force|, |torque| / 1 m) / (m g) of ``residual`` [..., 6] (N, N m; force
    first) and ``body_weight`` [...] (N); zeros where ``residual`` is None."""
    weight = np.asarray(body_weight, dtype=np.float64)
    if residual is None:
        return np.zeros(weight.shape)
    residual = np.asarray(residual, dtype=np.float64)
    force = np.linalg.norm(residual[..., :3], axis=-1)
    torque = np.linalg.norm(residual[..., 3:6], axis=-1)
    return np.maximum(force, torque) / weight


def summarize(shares: Iterable[np.ndarray], bound: float) -> dict:
    """``{"residual_bound", "mean", "p95", "steps"}`` of every step's share pooled (body weights);
    mean and p95 are None with no step."""
    parts = [np.ravel(s) for s in shares if s is not None and np.size(s)]
    pooled = np.concatenate(parts) if parts else np.zeros(0)
    if not pooled.size:
        return {"residual_bound": float(bound), "mean": None, "p95": None, "steps": 0}
    return {
        "residual_bound": float(bound),
        "mean": float(pooled.mean()),
        "p95": float(np.percentile(pooled, 95)),
        "steps": int(pooled.size),
    }
