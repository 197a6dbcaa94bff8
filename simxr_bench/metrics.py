"""Pose metrics of the SimXR / PHC tables (the metric code of ZhengyiLuo/PHC and ZhengyiLuo/SimXR).

Inputs are per-sequence joint positions [T, J, 3] in metres, world frame, of
the same skeleton; outputs are millimetres (per frame: mm, mm/frame,
mm/frame^2 at 30 fps; no division by dt).

* G-MPJPE: mean joint distance, no alignment.
* MPJPE: SimXR's device-relative error: each skeleton's head (the device)
  subtracted from its joints (``relative_to="head"``); PHC subtracts the
  root instead (``relative_to="root"``).
* PA-MPJPE: root subtracted, then per frame a similarity Procrustes fit of
  prediction to ground truth (scale, rotation with det = +1, translation).
* vel: | (X[1:] - X[:-1])_pred - (...)_gt | per joint; acc: the same with
  X[:-2] - 2 X[1:-1] + X[2:].
* Aggregation: every per-frame value of every sequence pooled, then one mean
  (frame-weighted); the first frame of each sequence is dropped from the
  position errors (PHC), since it is the reset state; vel and acc keep every
  difference (the first ones already involve simulated frames).

Errors are computed on the joints ``joints`` (default: SimXR's 11 evaluation
joints; :data:`ALL_JOINTS` for PHC's all-joint variant). The head and root
used for alignment are always the skeleton's own.

The metrics are one table, :data:`METRICS` (a :class:`Metric` per figure: its
key in the evaluation files, its label, unit, per-frame function, joints,
whether it needs physics, which way is better, how it is printed). The
evaluation files, the console tables and the report read it: adding a metric
is one entry (:func:`register`, or :func:`registered` for a ``with`` block).
Succ is the one per-sequence entry (no per-frame function): the share of
sequences that succeeded, a fraction in the files, a percentage when shown.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from simxr_data.skeleton import EVAL_JOINTS, JOINT_INDEX, NUM_JOINTS

ALL_JOINTS: tuple[int, ...] = tuple(range(NUM_JOINTS))
HEAD = JOINT_INDEX["Head"]
ROOT = JOINT_INDEX["Pelvis"]

#: a per-frame metric: (pred [T, 24, 3], gt [T, 24, 3], joints, anchor joint) -> values [T - differences]
FrameFunction = Callable[[np.ndarray, np.ndarray, list[int], int], np.ndarray]


@dataclass(frozen=True)
class Metric:
    """One figure of every table: how it is computed, stored and shown.

    ``key`` names it in the evaluation files (rows, per-episode sums) and in code;
    ``label`` is how console tables print its column, ``column`` the report's header
    (default: the label). ``per_frame`` computes its per-frame values of one sequence
    (None: a per-sequence figure, Succ). ``differences``: what it compares, 0 positions (the
    first frame of a sequence dropped, the reset state), 1 velocities, 2 accelerations (every
    difference kept); the per-episode sums of the files list metrics in that order.
    ``joints``: the joints it is always computed on (None: the table's, 11 or 24).
    ``needs_physics``: undefined for a method without a simulated body in the world
    (UnrealEgo: None in its table). ``scale``: shown value per stored value (Succ: a
    fraction shown in %). ``digits``: decimals printed. ``ablation``: in the ablation table
    (Table 5). ``plan``: the imitation table also scores it against the reference as the
    plan smooths it (``<key>_plan``).
    """

    key: str
    label: str
    unit: str
    per_frame: FrameFunction | None
    differences: int = 0
    joints: tuple[int, ...] | None = None
    needs_physics: bool = False
    lower_is_better: bool = True
    scale: float = 1.0
    digits: int = 1
    ablation: bool = True
    plan: bool = False
    column: str = ""

    def __post_init__(self) -> None:
        if not self.column:
            object.__setattr__(self, "column", self.label)

    def text(self, value: float | None) -> str:
        """The value as the console tables print it ("-" where there is none)."""
        if value is None:
            return "-"
        shown = f"{value * self.scale:.{self.digits}f}"
        return f"{shown} %" if self.unit == "%" else shown


def _dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mean joint distance per frame (mm) of [T, J, 3] arrays in metres."""
    return np.linalg.norm(a - b, axis=-1).mean(axis=-1) * 1000.0


def g_mpjpe(pred: np.ndarray, gt: np.ndarray, joints: list[int], anchor: int) -> np.ndarray:
    """Global: no alignment."""
    return _dist(pred[:, joints], gt[:, joints])


def mpjpe(pred: np.ndarray, gt: np.ndarray, joints: list[int], anchor: int) -> np.ndarray:
    """Each skeleton's ``anchor`` joint (the head: device-relative) subtracted."""
    return _dist(pred[:, joints] - pred[:, anchor : anchor + 1], gt[:, joints] - gt[:, anchor : anchor + 1])


def _pa_aligned(pred: np.ndarray, gt: np.ndarray, joints: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(prediction aligned onto the ground truth, ground truth) [T, J, 3]: both root-relative,
    the prediction moved by the per-frame similarity Procrustes fit (:func:`procrustes_align`)."""
    p_root = pred[:, joints] - pred[:, ROOT : ROOT + 1]
    g_root = gt[:, joints] - gt[:, ROOT : ROOT + 1]
    return procrustes_align(p_root, g_root), g_root


def pa_mpjpe(pred: np.ndarray, gt: np.ndarray, joints: list[int], anchor: int) -> np.ndarray:
    """Root subtracted, then the per-frame similarity Procrustes fit."""
    return _dist(*_pa_aligned(pred, gt, joints))


def vel_error(pred: np.ndarray, gt: np.ndarray, joints: list[int], anchor: int) -> np.ndarray:
    """Per-frame velocity difference (mm/frame)."""
    return _dist(np.diff(pred[:, joints], axis=0), np.diff(gt[:, joints], axis=0))


def acc_error(pred: np.ndarray, gt: np.ndarray, joints: list[int], anchor: int) -> np.ndarray:
    """Second difference (mm/frame^2)."""
    j = joints
    return _dist(pred[:-2, j] - 2 * pred[1:-1, j] + pred[2:, j], gt[:-2, j] - 2 * gt[1:-1, j] + gt[2:, j])


SUCC = "succ"  # the per-sequence figure: the sequence kept SimXR's success rule throughout
PER_JOINT = "pa_mpjpe"  # the metric the per-joint analyses keep per joint (Tables 4 and A.1)

#: every metric, in the order of the tables' columns (module doc)
METRICS: dict[str, Metric] = {
    m.key: m
    for m in (
        Metric(SUCC, "Succ", "%", None, needs_physics=True, lower_is_better=False, scale=100.0, column="Succ (%)"),
        Metric("g_mpjpe", "G-MPJPE", "mm", g_mpjpe, needs_physics=True),
        Metric("mpjpe", "MPJPE", "mm", mpjpe, ablation=False),
        Metric("pa_mpjpe", "PA-MPJPE", "mm", pa_mpjpe, ablation=False),
        Metric("acc", "acc", "mm/frame^2", acc_error, differences=2, digits=2, plan=True),
        Metric("vel", "vel", "mm/frame", vel_error, differences=1, digits=2, plan=True),
    )
}


def register(metric: Metric) -> None:
    """Add ``metric`` to :data:`METRICS` (a ValueError if its key is taken)."""
    if metric.key in METRICS:
        raise ValueError(f"a metric {metric.key!r} is registered already")
    if metric.per_frame is None:
        raise ValueError(f"metric {metric.key!r} has no per-frame function (Succ is the one per-sequence metric)")
    METRICS[metric.key] = metric


@contextlib.contextmanager
def registered(metric: Metric) -> Iterator[Metric]:
    """:func:`register` ``metric`` for the ``with`` block, then remove it."""
    register(metric)
    try:
        yield metric
    finally:
        METRICS.pop(metric.key, None)


def table_metrics() -> list[Metric]:
    """Every metric, in the tables' column order."""
    return list(METRICS.values())


def frame_metrics() -> list[Metric]:
    """The per-frame metrics, in the order of the files' per-episode sums: positions,
    then velocities, then accelerations (module doc)."""
    return sorted((m for m in METRICS.values() if m.per_frame is not None), key=lambda m: m.differences)


def procrustes_align(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """``pred`` [..., J, 3] moved onto ``gt`` by the best similarity transform per item."""
    mu_p = pred.mean(axis=-2, keepdims=True)
    mu_g = gt.mean(axis=-2, keepdims=True)
    p, g = pred - mu_p, gt - mu_g
    cov = np.swapaxes(p, -1, -2) @ g  # [..., 3, 3]
    U, S, Vt = np.linalg.svd(cov)
    d = np.sign(np.linalg.det(np.swapaxes(Vt, -1, -2) @ np.swapaxes(U, -1, -2)))
    D = np.zeros_like(cov)
    D[..., 0, 0] = 1.0
    D[..., 1, 1] = 1.0
    D[..., 2, 2] = d
    R = np.swapaxes(Vt, -1, -2) @ D @ np.swapaxes(U, -1, -2)  # rotation taking p onto g
    var = np.sum(p**2, axis=(-2, -1))
    scale = np.sum(S * np.diagonal(D, axis1=-2, axis2=-1), axis=-1) / np.maximum(var, 1e-12)
    return scale[..., None, None] * (p @ np.swapaxes(R, -1, -2)) + mu_g


@dataclass(frozen=True)
class SequenceErrors:
    """Per-frame errors of one sequence, per metric key (mm, mm/frame, mm/frame^2; position
    errors without the first frame); ``errors.g_mpjpe`` reads ``errors.values["g_mpjpe"]``."""

    values: dict[str, np.ndarray]
    frames: int  # position-error frames

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self.__dict__["values"][name]
        except KeyError:
            raise AttributeError(name) from None


def sequence_errors(
    pred: np.ndarray,
    gt: np.ndarray,
    joints: tuple[int, ...] = EVAL_JOINTS,
    relative_to: str = "head",
    drop_first: bool = True,
) -> SequenceErrors:
    """Per-frame errors (every metric of :func:`frame_metrics`) of predicted joints ``pred``
    against ``gt`` (both [T, 24, 3], m)."""
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    if pred.shape != gt.shape or pred.ndim != 3 or pred.shape[-1] != 3:
        raise ValueError(f"pred and gt must both be [T, J, 3]; got {pred.shape} and {gt.shape}")
    if relative_to not in ("head", "root"):
        raise ValueError(f"relative_to must be 'head' or 'root', got {relative_to!r}")
    start = 1 if drop_first and pred.shape[0] > 1 else 0
    anchor = HEAD if relative_to == "head" else ROOT
    values = {}
    for m in frame_metrics():
        v = m.per_frame(pred, gt, list(m.joints or joints), anchor)
        values[m.key] = v[start:] if m.differences == 0 else v
    return SequenceErrors(values, pred.shape[0] - start)


@dataclass(frozen=True)
class MetricSummary:
    """Frame-weighted means over sequences (mm), their count and success rates."""

    sequences: int
    frames: int
    values: dict[str, float] = field(default_factory=dict)  # metric key -> mean

    def __getitem__(self, name: str) -> float:
        return self.values[name]


def aggregate(errors: list[SequenceErrors]) -> MetricSummary:
    """Pool every per-frame value of every sequence, then average (module doc)."""
    values = {}
    for m in frame_metrics():
        parts = [e.values[m.key] for e in errors if m.key in e.values and e.values[m.key].size]
        values[m.key] = float(np.concatenate(parts).mean()) if parts else float("nan")
    return MetricSummary(len(errors), int(sum(e.frames for e in errors)), values)


def error_sums(errors: SequenceErrors) -> dict[str, list[float]]:
    """Per metric ``[sum, count]`` of one sequence's per-frame values: what a bootstrap over
    sequences re-pools, since :func:`aggregate`'s frame-weighted mean of a set of sequences is
    the sum of their sums over the sum of their counts."""
    return {k: [float(v.sum()), int(v.size)] for k, v in errors.values.items()}


def per_joint_pa_mpjpe(
    pred: np.ndarray, gt: np.ndarray, joints: tuple[int, ...] = EVAL_JOINTS, drop_first: bool = True
) -> np.ndarray:
    """PA-MPJPE per frame and joint [T', J] (mm): the same alignment as
    :func:`sequence_errors` (root subtracted, Procrustes over ``joints``), kept per joint
    (the paper's Table 4 and A.1); the first frame dropped as there."""
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    aligned, g_root = _pa_aligned(pred, gt, list(joints))
    err = np.linalg.norm(aligned - g_root, axis=-1) * 1000.0
    return err[1:] if drop_first and pred.shape[0] > 1 else err
