"""The paper's tables, built from saved evaluation files only (no re-evaluation).

Inputs: ``simxr-eval`` files (``simxr-bench eval simxr --out``), run folders
holding one or more of them, and ``simxr-imitation`` files (``simxr-bench eval
imitator --out``), all of one rig. Each method result is labelled by what its
configuration changes from the full method (``no vision``, ``no headset``,
``BN``, ``GRU``, ``no distillation (PPO)``, ``9-d headset``; none: ``full``).

Tables (:class:`Table`; measured rows, then the paper's published ones from
:mod:`.paper`): ``table2`` (methods on rendered data), ``table3`` (methods on
real data: evaluations whose dataset identity says ``source: "adt"``; a dataset
without the key counts as rendered), ``table4`` (PA-MPJPE per joint),
``table5`` (ablations), ``table_a1`` (in frame / visible per joint),
``table_a3`` (teachers), ``table_a4`` (GRU against per-frame), ``orderings``
(the paper's comparative claims checked, :mod:`.orderings`). Rows use the
``all`` sequences scored ``until fall`` on 11 joints, as the paper's tables.
Tables 4, 5, A.1 and A.4 are the paper's synthetic-test analyses and take the
rendered-data evaluations only.

A row is one run's settings: the evaluations of runs that differ only in their
seed are one row (:class:`~.rows.Row`), its figures the mean over seeds with a 95 %
bootstrap interval over test sequences and seeds (:mod:`.intervals`; none for
files without per-sequence scores). Every row states its residual bound and the
assistance it used, and its training conditions (budget, teacher mixture,
replay, head, encoder, seeds); a row whose budget or settings differ from the
table's reference row (the full SimXR's, else the first) says how in its
``conditions`` column. Evaluations of different datasets or splits are refused.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simxr_data.errors import InputError
from simxr_data.skeleton import EVAL_JOINTS, JOINT_NAMES

from ..eval.imitation import IMITATION_FORMAT
from ..eval.method import EVAL_FORMAT, EVAL_VERSION
from ..eval.trained import sample_budget
from ..metrics import METRICS, PER_JOINT, SUCC, Metric, table_metrics
from . import paper
from .intervals import SequenceScores
from .orderings import orderings_table
from .rows import (
    DAGGER_ONLY,
    SETTINGS,
    TRAINING,
    Row,
    conditions,
    group_rows,
    reference_row,
    settings_note,
    training_columns,
)
from .table import Table

JOINTS = [JOINT_NAMES[j] for j in EVAL_JOINTS]
RESIDUAL_NOTE = (
    "Residual: the simulated body may be pushed at the Pelvis by a bounded external wrench (SimXR's residual "
    "force, as in PHC's residual force control option), at most the row's bound x body weight (torque x 1 m); "
    "the paper's PHC teacher uses none. 'used' is the applied wrench as a share of body weight over the "
    "evaluated steps (mean / 95th percentile)."
)


@dataclass(frozen=True)
class Result:
    """One saved evaluation."""

    path: Path
    data: dict

    @property
    def kind(self) -> str:
        return "method" if self.data.get("format") == EVAL_FORMAT else "imitation"

    @property
    def rig(self) -> str:
        if self.kind == "method":
            return str(self.data["source"]["dataset"].get("rig", ""))
        return str(self.data.get("rig", ""))

    @property
    def data_source(self) -> str:
        """Where the evaluated dataset's frames come from: "render" (simxr-data render) or
        "adt" (real Aria recordings, simxr-data adt-shards); "render" when unrecorded."""
        if self.kind != "method":
            return "render"
        return str(self.data["source"].get("dataset", {}).get("source") or "render")

    @property
    def config(self) -> dict:
        return self.data.get("model", {}).get("config", {})

    @property
    def run(self) -> str:
        """The run folder the evaluated checkpoint lies in (the file's folder if none is named)."""
        checkpoint = self.data.get("source", {}).get("checkpoint") if self.kind == "method" else None
        return Path(checkpoint).parent.name if checkpoint else self.path.parent.name

    @property
    def backbone(self) -> str:
        """The image backbone, "none" where the images are not read (no vision)."""
        return str(self.config.get("backbone", "")) if self.config.get("vision", True) else "none"

    @property
    def variant(self) -> str:
        c, t = self.config, self.data.get("model", {}).get("train_config", {})
        parts = [
            name
            for name, on in (
                ("no vision", not c.get("vision", True)),
                ("no headset", not c.get("headset", True)),
                ("BN", c.get("norm") == "batch"),
                ("GRU", c.get("gru", False)),
                ("no distillation (PPO)", t.get("objective") == "ppo"),
                ("9-d headset", c.get("headset_feature") == "paper9"),
            )
            if on
        ]
        return ", ".join(parts) or "full"

    @property
    def train_config(self) -> dict:
        return self.data.get("model", {}).get("train_config", {})

    @property
    def seed(self) -> int | None:
        return self.train_config.get("seed")

    @property
    def budget(self) -> int | None:
        """The run's sample budget: ``samples`` of its training config, else epochs x envs x horizon."""
        recorded = self.data.get("source", {}).get("budget") if self.kind == "method" else None
        return int(recorded) if recorded else sample_budget(self.train_config)

    @property
    def trained_samples(self) -> int | None:
        return self.data.get("source", {}).get("samples") if self.kind == "method" else None

    @property
    def complete(self) -> bool:
        """The run trained its whole budget (False: stopped early, e.g. by --max-minutes)."""
        done, budget = self.trained_samples, self.budget
        return done is None or budget is None or done >= budget

    @property
    def encoder(self) -> str:
        if self.kind != "method" or not self.config.get("vision", True) or "backbone" not in self.config:
            return "none"
        if self.config.get("encoder_kind"):
            return self.config["encoder_kind"]
        return "frozen, pose-pretrained" if self.config.get("frozen_encoder") else "end-to-end"

    @property
    def assistance(self) -> dict:
        return self.data.get("assistance") or {}

    @property
    def dataset_key(self) -> tuple[str | None, str | None]:
        """(dataset configuration hash, split) of the evaluated sequences."""
        if self.kind == "method":
            src = self.data.get("source", {})
            return src.get("dataset", {}).get("config_hash"), src.get("split")
        ds = self.data.get("dataset") or {}
        return ds.get("identity", {}).get("config_hash"), ds.get("split")

    def settings(self) -> dict:
        """The compared training settings (:data:`SETTINGS`) and the budget; a PPO run's
        DAgger-only ones left out."""
        t = self.train_config
        keys = [k for k in SETTINGS if not (t.get("objective") == "ppo" and k in DAGGER_ONLY)]
        return {"budget": self.budget, **{k: t.get(k) for k in keys if k in t}}

    def scores(self, key: str, joint: str | None = None) -> SequenceScores | None:
        """Per-sequence pieces of figure ``key`` (a metric of :data:`~simxr_bench.metrics.METRICS`,
        or with ``joint`` that joint's PA-MPJPE) from the file's episodes; None where the file has none."""
        eps = self.data.get("episodes") or []
        names, sums, counts = [], [], []
        for e in eps:
            if key == SUCC:
                ok = e.get("success", e.get("simxr_success"))
                if ok is None:
                    return None
                piece = [float(ok), 1]
            else:
                table = (e.get("per_joint_pa") or {}) if joint else (e.get("errors") or {})
                piece = table.get(joint or key)
                if piece is None:
                    return None
            names.append(e["name"]), sums.append(piece[0]), counts.append(piece[1])
        if not names:
            return None
        order = sorted(range(len(names)), key=names.__getitem__)
        return SequenceScores(
            tuple(names[i] for i in order), np.array(sums, float)[order], np.array(counts, float)[order]
        )

    def row(self, label: str = "all", scoring: str = "until fall", joints: int = 11) -> dict:
        for r in self.data["rows"]:
            if r["label"] == label and r["scoring"] == scoring and r["joints"] == joints:
                return r
        raise InputError(self.path, f"has no {label!r} row scored {scoring!r} on {joints} joints")


def load_results(paths: list[str | Path]) -> list[Result]:
    """Evaluation files and run folders (module doc), checked; one-line errors otherwise."""
    results: list[Result] = []
    for p in map(Path, paths):
        files = sorted(p.glob("*.json")) if p.is_dir() else [p]
        if not p.exists():
            raise InputError(p, "not found")
        found = [r for r in (_read(f, strict=not p.is_dir()) for f in files) if r is not None]
        if not found:
            raise InputError(
                p,
                "holds no evaluation: run simxr-bench eval simxr --checkpoint RUN/ "
                "--dataset DS --out RUN/test.json first",
            )
        results += found
    rigs = sorted({r.rig for r in results})
    if len(rigs) > 1:
        raise InputError(results[0].path, f"the evaluations mix rigs ({', '.join(rigs)}): report one rig at a time")
    _check_one_dataset(results)
    return results


def _check_one_dataset(results: list[Result]) -> None:
    """The methods of one table must be evaluated on one dataset and split (rendered and real
    data apart); a teacher evaluated on a dataset must use that dataset (any split)."""
    methods = [r for r in results if r.kind == "method"]
    for source in ("render", "adt"):
        group = [r for r in methods if r.data_source == source]
        keys = sorted({r.dataset_key for r in group}, key=str)
        if len(keys) > 1:
            (h1, s1), (h2, s2) = keys[0], keys[1]
            what = f"splits {s1} and {s2}" if h1 == h2 else f"datasets {str(h1)[:12]} and {str(h2)[:12]}"
            first = next(r for r in group if r.dataset_key == keys[1])
            raise InputError(
                first.path,
                f"the evaluations compare {what}: every method of a report is evaluated on one dataset "
                "and split (re-run eval on the same --dataset and --split)",
            )
    rendered = {r.dataset_key[0] for r in methods if r.data_source == "render" and r.dataset_key[0]}
    for r in results:
        if r.kind == "imitation" and r.dataset_key[0] and rendered and r.dataset_key[0] not in rendered:
            raise InputError(r.path, "evaluates the teacher on another dataset than the methods'")


def _read(path: Path, strict: bool) -> Result | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        if strict:
            raise InputError(path, f"cannot read: {exc}") from None
        return None
    fmt = data.get("format") if isinstance(data, dict) else None
    if fmt not in (EVAL_FORMAT, IMITATION_FORMAT):
        if strict:
            raise InputError(
                path, f"not an evaluation file (format {fmt!r}; expected {EVAL_FORMAT} or {IMITATION_FORMAT})"
            )
        return None
    if int(data.get("version", 0)) != EVAL_VERSION:
        raise InputError(path, f"{fmt} version {data.get('version')}; this toolkit reads version {EVAL_VERSION}")
    return Result(path, data)


def _pct(v: float | None) -> float | None:
    return None if v is None else 100.0 * v


def _figures(row: Row, metrics: list[Metric] | None = None) -> list:
    """The row's figure of each metric (default: every one, in the tables' order)."""
    return [row.estimate(m.key) for m in (table_metrics() if metrics is None else metrics)]


def _columns(metrics: list[Metric] | None = None) -> list[str]:
    return [m.column for m in (table_metrics() if metrics is None else metrics)]


def _published(figures: tuple, layout: tuple[str, ...] = paper.METRICS, metrics: list[Metric] | None = None) -> list:
    """The paper's ``figures`` (in the order ``layout`` names them) under the tables' metric
    columns; None for a metric the paper does not report."""
    by_key = dict(zip(layout, figures))
    return [by_key.get(m.key) for m in (table_metrics() if metrics is None else metrics)]


def build_tables(results: list[Result]) -> list[Table]:
    every_method = [r for r in results if r.kind == "method"]
    methods = group_rows([r for r in every_method if r.data_source != "adt"])  # Tables 2, 4, 5, A.1, A.4
    real = group_rows([r for r in every_method if r.data_source == "adt"])
    simxr = [r for r in methods if r.method == "simxr"]  # the ablation tables are SimXR's
    teachers = group_rows([r for r in results if r.kind == "imitation"])
    reference = reference_row(methods)
    tables = []
    t2 = Table(
        "table2",
        "Table 2: methods on the synthetic test split",
        [
            "method",
            "run",
            "variant",
            "backbone",
            "size (MB)",
            "physics",
            "residual bound",
            "residual used",
            *TRAINING,
            "split",
            "sequences",
            "frames",
            *_columns(),
            "conditions",
        ],
        paper_columns=["method", "size (MB)", "physics", *_columns()],
        note="Succ: headset within 0.5 m throughout; errors on 11 joints, failed sequences scored until the "
        "fall; MPJPE device-relative; [low, high]: 95 % bootstrap interval over test sequences (and seeds). "
        + RESIDUAL_NOTE
        + " "
        + settings_note(reference)
        + " "
        + paper.PAPER_SCALE,
    )
    for row in methods:
        r, first = row.first, row.first.row()
        bound, used = row.assistance()
        t2.rows.append(
            [
                row.method,
                row.run,
                row.variant,
                r.backbone,
                r.data["model"].get("size_mb"),
                "yes" if r.data["model"].get("physics", True) else "no",
                bound if r.data["model"].get("physics", True) else "-",
                used,
                *training_columns(row),
                r.data["source"].get("split"),
                first["sequences"],
                first["frames"],
                *_figures(row),
                conditions(row, reference),
            ]
        )
    t2.paper_rows = [[k, v[0], "yes" if v[1] else "no", *_published(v[2:])] for k, v in paper.TABLE2.items()]
    tables.append(t2)

    t3 = Table(
        "table3",
        "Table 3: methods on real data (ADT)",
        ["method", "run", "variant", "residual bound", "residual used", "seeds", "sequences", "frames", *_columns()],
        paper_columns=["method", *_columns()],
        note="Evaluations on datasets made from real recordings (Aria Digital Twin, simxr-data adt-shards); "
        "Succ, errors, intervals and scoring as Table 2. " + RESIDUAL_NOTE + " " + paper.PAPER_SCALE_ADT,
    )
    for row in real:
        first = row.first.row()
        bound, used = row.assistance()
        t3.rows.append(
            [row.method, row.run, row.variant, bound, used, row.seeds, first["sequences"], first["frames"]]
            + _figures(row)
        )
    t3.paper_rows = [[k, *_published(v)] for k, v in paper.TABLE3.items()]
    tables.append(t3)

    t4 = Table(
        "table4",
        "Table 4: PA-MPJPE per joint (mm)",
        ["method", "run", "variant", *JOINTS],
        paper_columns=["method", *JOINTS],
        note="[low, high]: 95 % bootstrap interval over test sequences (and seeds).",
    )
    t4.rows = [
        [row.method, row.run, row.variant, *(row.estimate(PER_JOINT, joint=j) for j in JOINTS)] for row in methods
    ]
    t4.paper_rows = [[k, *(v[j] for j in JOINTS)] for k, v in paper.TABLE4.items()]
    tables.append(t4)

    ablation = [m for m in table_metrics() if m.ablation]
    t5 = Table(
        "table5",
        "Table 5: ablations",
        [
            "run",
            "variant",
            "backbone",
            "residual bound",
            "residual used",
            *TRAINING,
            "split",
            *_columns(ablation),
            "conditions",
        ],
        paper_columns=["variant", *_columns(ablation)],
        note="Intervals as Table 2. " + RESIDUAL_NOTE,
    )
    for row in simxr:
        bound, used = row.assistance()
        t5.rows.append(
            [
                row.run,
                row.variant,
                row.first.backbone,
                bound,
                used,
                *training_columns(row),
                row.first.data["source"].get("split"),
                *_figures(row, ablation),
                conditions(row, reference),
            ]
        )
    layout = tuple(k for k in paper.METRICS if METRICS[k].ablation)  # the paper's Table 5 columns
    t5.paper_rows = [[k, *_published(v, layout, ablation)] for k, v in paper.TABLE5.items()]
    tables.append(t5)

    ta1 = Table(
        "table_a1",
        "Table A.1: in frame and visible, PA-MPJPE per joint (mm)",
        [
            "variant",
            "joint",
            "in frame (%)",
            "PA in frame",
            "PA out of frame",
            "visible (%)",
            "PA visible",
            "PA occluded",
        ],
        paper_columns=["joint", "in frame (%)", "PA in frame", "PA out of frame"],
        note="in frame: the joint projects into at least one camera (the paper's approximation); visible: "
        "in frame and not occluded (this project's labels); the first seed of each row; no intervals.",
    )
    for row in simxr:
        for a in row.first.data["in_frame"]:
            ta1.rows.append(
                [
                    row.variant,
                    a["joint"],
                    _pct(a["in_frame"]),
                    a["pa_in_frame"],
                    a["pa_out_of_frame"],
                    _pct(a["visible"]),
                    a["pa_visible"],
                    a["pa_occluded"],
                ]
            )
    ta1.paper_rows = [[j, *v] for j, v in paper.TABLE_A1.items()]
    tables.append(ta1)

    ta3 = Table(
        "table_a3",
        "Table A.3: teachers (imitation of the reference)",
        ["teacher", "source", "residual bound", "residual used", "sequences", *_columns()],
        paper_columns=["teacher", *_columns()],
        note="Intervals as Table 2. " + RESIDUAL_NOTE,
    )
    for row in teachers:
        r = row.first
        bound, used = row.assistance()
        ta3.rows.append(
            [r.data["imitator"], r.data["source"], bound, used, r.data["rows"][0]["sequences"], *_figures(row)]
        )
    ta3.paper_rows = [[k, *_published(v)] for k, v in paper.TABLE_A3.items()]
    tables.append(ta3)

    ta4 = Table(
        "table_a4",
        "Table A.4: GRU against per-frame",
        ["variant", "seeds", *_columns()],
        paper_columns=["variant", *_columns()],
    )
    for row in simxr:
        if row.variant in ("full", "GRU"):
            ta4.rows.append([row.variant, row.seeds, *_figures(row)])
    ta4.paper_rows = [[k, *_published(v)] for k, v in paper.TABLE_A4.items()]
    tables.append(ta4)
    tables.append(orderings_table(methods, reference))
    return tables
