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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from simxr_data.skeleton import EVAL_JOINTS, JOINT_INDEX, NUM_JOINTS

ALL_JOINTS: tuple[int, ...] = tuple(range(NUM_JOINTS))
HEAD = JOINT_INDEX["Head"]
ROOT = JOINT_INDEX["Pelvis"]
METRIC_NAMES = ("g_mpjpe", "mpjpe", "pa_mpjpe", "vel", "acc")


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
    """Per-frame errors of one sequence (mm, mm/frame, mm/frame^2), first frame dropped."""

    g_mpjpe: np.ndarray
    mpjpe: np.ndarray
    pa_mpjpe: np.ndarray
    vel: np.ndarray
    acc: np.ndarray

    @property
    def frames(self) -> int:
        return int(self.g_mpjpe.shape[0])


def sequence_errors(
    pred: np.ndarray,
    gt: np.ndarray,
    joints: tuple[int, ...] = EVAL_JOINTS,
    relative_to: str = "head",
    drop_first: bool = True,
) -> SequenceErrors:
    """Per-frame errors of predicted joints ``pred`` against ``gt`` (both [T, 24, 3], m)."""
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    if pred.shape != gt.shape or pred.ndim != 3 or pred.shape[-1] != 3:
        raise ValueError(f"pred and gt must both be [T, J, 3]; got {pred.shape} and {gt.shape}")
    if relative_to not in ("head", "root"):
        raise ValueError(f"relative_to must be 'head' or 'root', got {relative_to!r}")
    start = 1 if drop_first and pred.shape[0] > 1 else 0
    j = list(joints)
    anchor = HEAD if relative_to == "head" else ROOT

    def dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.linalg.norm(a - b, axis=-1).mean(axis=-1) * 1000.0

    g_mpjpe = dist(pred[:, j], gt[:, j])
    mpjpe = dist(pred[:, j] - pred[:, anchor : anchor + 1], gt[:, j] - gt[:, anchor : anchor + 1])
    p_root = pred[:, j] - pred[:, ROOT : ROOT + 1]
    g_root = gt[:, j] - gt[:, ROOT : ROOT + 1]
    pa = dist(procrustes_align(p_root, g_root), g_root)
    vel = dist(np.diff(pred[:, j], axis=0), np.diff(gt[:, j], axis=0))
    acc_p = pred[:-2, j] - 2 * pred[1:-1, j] + pred[2:, j]
    acc_g = gt[:-2, j] - 2 * gt[1:-1, j] + gt[2:, j]
    acc = dist(acc_p, acc_g)
    return SequenceErrors(g_mpjpe[start:], mpjpe[start:], pa[start:], vel, acc)


@dataclass(frozen=True)
class MetricSummary:
    """Frame-weighted means over sequences (mm), their count and success rates."""

    sequences: int
    frames: int
    values: dict[str, float] = field(default_factory=dict)  # METRIC_NAMES -> mean

    def __getitem__(self, name: str) -> float:
        return self.values[name]


def aggregate(errors: list[SequenceErrors]) -> MetricSummary:
    """Pool every per-frame value of every sequence, then average (module doc)."""
    values = {}
    for name in METRIC_NAMES:
        parts = [getattr(e, name) for e in errors if getattr(e, name).size]
        values[name] = float(np.concatenate(parts).mean()) if parts else float("nan")
    return MetricSummary(len(errors), int(sum(e.frames for e in errors)), values)


def error_sums(errors: SequenceErrors) -> dict[str, list[float]]:
    """Per metric ``[sum, count]`` of one sequence's per-frame values: what a bootstrap over
    sequences re-pools, since :func:`aggregate`'s frame-weighted mean of a set of sequences is
    the sum of their sums over the sum of their counts."""
    return {name: [float(getattr(errors, name).sum()), int(getattr(errors, name).size)] for name in METRIC_NAMES}


def per_joint_pa_mpjpe(
    pred: np.ndarray, gt: np.ndarray, joints: tuple[int, ...] = EVAL_JOINTS, drop_first: bool = True
) -> np.ndarray:
    """PA-MPJPE per frame and joint [T', J] (mm): the same alignment as
    :func:`sequence_errors` (root subtracted, Procrustes over ``joints``), kept per joint
    (the paper's Table 4 and A.1); the first frame dropped as there."""
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    j = list(joints)
    p_root = pred[:, j] - pred[:, ROOT : ROOT + 1]
    g_root = gt[:, j] - gt[:, ROOT : ROOT + 1]
    err = np.linalg.norm(procrustes_align(p_root, g_root) - g_root, axis=-1) * 1000.0
    return err[1:] if drop_first and pred.shape[0] > 1 else err
