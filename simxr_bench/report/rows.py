"""The report's rows: the evaluations of one run's settings pooled over seeds, and their conditions.

A :class:`Row` holds the evaluations (:class:`~.tables.Result`) of runs that differ only in
their seed; its figures are the mean over seeds with a bootstrap interval over test sequences
and seeds (:mod:`.intervals`). :func:`conditions` says how a row's training differs from the
table's reference row (:func:`reference_row`: the full SimXR's, else the first).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..eval.imitation import figure
from ..metrics import METRICS
from .intervals import Estimate, interval

if TYPE_CHECKING:
    from .tables import Result

#: what SimXR, each ablation and KinPoly-v share at one scale (the DAgger loop's settings);
#: the training config's keys, with the labels the conditions column uses
SETTINGS = {
    "teacher": "teacher",
    "teacher_residual": "residual bound",
    "teacher_mix": "teacher mixture",
    "teacher_mix_samples": "mixture samples",
    "replay": "replay",
    "lr": "lr",
    "minibatch": "minibatch",
    "mini_epochs": "passes",
    "num_envs": "envs",
    "horizon": "horizon",
    "episode_length": "episode length",
}
#: settings a PPO run (no teacher) has no use for
DAGGER_ONLY = ("teacher", "teacher_mix", "teacher_mix_samples", "replay")


@dataclass
class Row:
    """The evaluations of one run's settings that differ only in their seed (module doc)."""

    results: list[Result]

    @property
    def first(self) -> Result:
        return self.results[0]

    @property
    def method(self) -> str:
        return self.first.data.get("method", self.first.data.get("imitator", ""))

    @property
    def variant(self) -> str:
        return self.first.variant

    @property
    def run(self) -> str:
        return ", ".join(r.run for r in self.results)

    @property
    def seeds(self) -> int:
        return len(self.results)

    @property
    def complete(self) -> bool:
        return all(r.complete for r in self.results)

    def estimate(self, key: str, label: str = "all", joint: str | None = None) -> Estimate | None:
        """Figure ``key`` (:data:`~simxr_bench.metrics.METRICS`, as shown: Succ in %) of the
        row: mean over seeds, with its interval where every file holds per-sequence scores
        (``all`` sequences, scored until the fall, 11 joints); ``joint``: that joint's PA-MPJPE."""
        if joint is not None:
            values = [r.data.get("per_joint_pa_mpjpe", {}).get(joint) for r in self.results]
        elif self.first.kind == "imitation":
            values = [figure(r.data["rows"][0], key) for r in self.results]
        else:
            values = [r.row(label).get(key) for r in self.results]
        if any(v is None for v in values):
            return None
        scale = METRICS[key].scale if joint is None else 1.0
        pieces = [r.scores(key, joint) for r in self.results]
        if label == "all" and all(p is not None for p in pieces):
            try:
                return interval(pieces).scaled(scale)
            except ValueError:  # seeds evaluated on other sequences: no interval
                pass
        return Estimate(float(np.mean(values)) * scale)

    def assistance(self) -> tuple[float | None, str]:
        """(the residual bound, "mean / p95" of the wrench used, over the seeds' means)."""
        parts = [r.assistance for r in self.results]
        bound = parts[0].get("residual_bound")
        if any(p.get("mean") is None for p in parts):
            return bound, "-"
        mean = float(np.mean([p["mean"] for p in parts]))
        p95 = float(np.mean([p["p95"] for p in parts]))
        return bound, f"{mean:.3f} / {p95:.3f}"


def _group_key(r: Result) -> str:
    if r.kind != "method":
        return json.dumps([str(r.path)])
    config = {k: v for k, v in r.config.items()}
    t = {k: v for k, v in r.train_config.items() if k not in ("seed", "workers", "threads", "device", "ray")}
    return json.dumps([r.data["method"], r.data_source, config, t], sort_keys=True, default=str)


def group_rows(results: list[Result]) -> list[Row]:
    """One :class:`Row` per run setting (seeds together), in the order first given; an
    evaluation whose seed is already in its row is left out."""
    rows: dict[str, Row] = {}
    for r in results:
        row = rows.setdefault(_group_key(r), Row([]))
        if r.seed is None or r.seed not in {x.seed for x in row.results}:
            row.results.append(r)
    return list(rows.values())


def reference_row(rows: list[Row]) -> Row | None:
    """The row a table's conditions are measured against: the full SimXR's, else the first."""
    full = [r for r in rows if r.method == "simxr" and r.variant == "full"]
    return (full or rows or [None])[0]


def conditions(row: Row, reference: Row | None) -> str:
    """``as the table`` or what differs from ``reference`` (budget and :data:`SETTINGS`), and
    ``incomplete`` where a seed stopped before its budget."""
    if not row.first.data.get("model", {}).get("physics", True):
        stop = "until its validation loss stopped falling" if row.first.train_config.get("patience") else "its epochs"
        return f"supervised on the training frames, {stop} (no simulation budget)"
    notes = [] if row.complete else ["incomplete (stopped before its budget)"]
    if reference is not None and reference is not row:
        mine, theirs = row.first.settings(), reference.first.settings()
        for key, value in mine.items():
            if key in theirs and theirs[key] != value:
                label = "budget" if key == "budget" else SETTINGS[key]
                notes.append(f"{label} {value} (table: {theirs[key]})")
    return "; ".join(notes) or "as the table"


def _mix(t: dict) -> str:
    if not t.get("teacher_mix"):
        return "none" if t.get("objective") != "ppo" else "-"
    span = t.get("teacher_mix_samples") or t.get("teacher_mix_epochs")
    unit = "samples" if t.get("teacher_mix_samples") else "epochs"
    return f"{t['teacher_mix']:g} -> 0 over {span:,} {unit}"


def _head(config: dict) -> str:
    mlp = config.get("mlp")
    return "x".join(str(m) for m in mlp) if mlp else "-"


def training_columns(row: Row) -> list:
    """Budget, samples trained, wall time, teacher mixture, replay, head, encoder, seeds."""
    r, t = row.first, row.first.train_config
    minutes = [x.data.get("source", {}).get("train_seconds") for x in row.results]
    wall = None if any(m is None for m in minutes) else float(np.mean(minutes)) / 60.0
    dagger = "num_envs" in t and t.get("objective") != "ppo"  # a DAgger run (no PPO, no supervised method)
    return [
        r.budget,
        r.trained_samples,
        wall,
        _mix(t) if dagger else "-",
        t.get("replay", "-") if dagger else "-",
        _head(r.config),
        r.encoder,
        row.seeds,
    ]


TRAINING = ["budget", "training samples", "training minutes", "teacher mixture", "replay", "head", "encoder", "seeds"]


def settings_note(reference: Row | None) -> str:
    """One sentence of the reference row's training conditions, for a table's note."""
    if reference is None or reference.first.kind != "method":
        return ""
    r, t = reference.first, reference.first.train_config
    parts = [
        f"teacher {t.get('teacher', '-')}",
        f"residual bound {t.get('teacher_residual', '-')}",
        f"teacher mixture {_mix(t)}",
        f"replay {t.get('replay', '-')}",
        f"budget {r.budget:,} samples" if r.budget else "budget -",
        f"backbone {r.backbone}",
        f"head {_head(r.config)}",
        f"encoder {r.encoder}",
        f"seeds {reference.seeds}",
    ]
    return f"Conditions of the reference row ({reference.run}): " + ", ".join(parts) + "."
