"""The orderings the SimXR paper finds, checked on measured evaluations with paired intervals.

The paper's comparative claims (Tables 2 and 5), each between two rows of the
report (:class:`~.tables.Row`: one run's settings, its seeds together):

1. SimXR ahead of KinPoly-v on Succ and on the joint errors (G-MPJPE,
   MPJPE, PA-MPJPE);
2. vision plus headset ahead of the headset alone (the no-vision ablation) on
   Succ and G-MPJPE;
3. distillation far ahead of RL from scratch (PPO): at least 20 points of Succ
   and a lower G-MPJPE (the paper: 94.3 % against 35.8 %);
4. GroupNorm at least as good as BatchNorm on Succ and G-MPJPE;
5. vision visibly used: the full student's wrists (the joints the cameras see
   most, Table A.1: in frame 92-97 % of the time) closer than the no-vision
   ablation's on PA-MPJPE. Not a claim of the paper's tables, but what its
   per-joint figures imply: a figure ``pa_mpjpe@JOINT`` is that joint's PA-MPJPE.

Per figure, the first row's advantage (Succ: first minus second; errors:
second minus first) is estimated with a paired bootstrap over the test
sequences both rows were evaluated on, seeds drawn per row
(:func:`~.intervals.paired_difference`), and given a verdict
(:func:`~.intervals.verdict`): ``found`` (the 95 % interval of the advantage
above 0, above 20 points for claim 3's Succ), ``reversed`` (below 0) or ``not
resolved`` (it holds 0). A claim is found when every figure is, reversed when
one is, else not resolved.

Rows are compared only like with like: both complete (trained their whole
budget), at the reference row's budget, with the same number of seeds, and with
per-sequence scores; otherwise the claim says why it is not compared. A claim
whose rows are missing is "not measured".
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..metrics import METRICS, SUCC
from .intervals import Estimate, paired_difference, verdict
from .table import Table

if TYPE_CHECKING:
    from .rows import Row

# (claim, first (method, variant), second, figures compared, Succ margin in points, the paper's figures)
CLAIMS = (
    (
        "SimXR ahead of KinPoly-v on Succ and joint errors",
        ("simxr", "full"),
        ("kinpoly_v", "full"),
        ("succ", "g_mpjpe", "mpjpe", "pa_mpjpe"),
        0.0,
        "SimXR: Succ 94.3 %, G-MPJPE 66.4, MPJPE 62.4, PA-MPJPE 40.0; KinPoly-v: 82.2 %, 66.7, 63.5, 42.8",
    ),
    (
        "vision plus headset ahead of headset only",
        ("simxr", "full"),
        ("simxr", "no vision"),
        ("succ", "g_mpjpe"),
        0.0,
        "full: Succ 94.3 %, G-MPJPE 66.4; no vision: 73.0 %, 118.9",
    ),
    (
        "distillation far ahead of RL from scratch",
        ("simxr", "full"),
        ("simxr", "no distillation (PPO)"),
        ("succ", "g_mpjpe"),
        20.0,
        "distillation: Succ 94.3 %, G-MPJPE 66.4; RL: 35.8 %, 226.1",
    ),
    (
        "GroupNorm at least as good as BatchNorm",
        ("simxr", "full"),
        ("simxr", "BN"),
        ("succ", "g_mpjpe"),
        0.0,
        "GN: Succ 94.3 %, G-MPJPE 66.4; BN: 93.8 %, 74.9",
    ),
    (
        "the wrists closer with vision than without (vision used)",
        ("simxr", "full"),
        ("simxr", "no vision"),
        ("pa_mpjpe@L_Wrist", "pa_mpjpe@R_Wrist"),
        0.0,
        "SimXR's wrists: PA-MPJPE 46.1 (left), 43.1 mm (right) (Table 4), in frame 92-97 % (Table A.1)",
    ),
)


def advantage(first: Row, second: Row, key: str, joint: str | None = None) -> Estimate:
    """The first row's advantage on figure ``key`` (Succ in points; errors in mm, positive
    where the first is lower; ``pa_mpjpe@JOINT`` or ``joint``: that joint's PA-MPJPE) with
    its paired interval; raises ValueError without per-sequence scores or shared sequences."""
    key, _, named = key.partition("@")
    joint = joint or named or None
    a = [r.scores(key, joint) for r in first.results]
    b = [r.scores(key, joint) for r in second.results]
    if any(x is None for x in a + b):
        raise ValueError("an evaluation file holds no per-sequence scores (re-run its eval)")
    metric = METRICS[key]
    diff = paired_difference(a, b) if joint is not None else paired_difference(a, b).scaled(metric.scale)
    return diff.negated() if metric.lower_is_better else diff


def _describe(e: Estimate, key: str) -> str:
    key, _, joint = key.partition("@")
    metric = METRICS[key]
    unit = "points" if metric.unit == "%" else metric.unit
    label = f"{metric.label} {joint}" if joint else metric.label
    return f"{label} {e.value:+.1f} {unit} [{e.low:+.1f}, {e.high:+.1f}]"


def why_not_comparable(first: Row, second: Row, reference: Row | None) -> str | None:
    """Why two rows are not compared like with like (module doc), or None."""
    for row in (first, second):
        if not row.complete:
            return f"{row.run} stopped before its budget"
        if reference is not None and row.first.budget != reference.first.budget:
            return (
                f"{row.run} trained another budget ({row.first.budget} samples; the table's {reference.first.budget})"
            )
    if first.seeds != second.seeds:
        return f"{first.seeds} seeds against {second.seeds}"
    return None


def _find(rows: list[Row], method: str, variant: str) -> Row | None:
    return next((r for r in rows if r.method == method and r.variant == variant), None)


def orderings_table(rows: list[Row], reference: Row | None = None) -> Table:
    """One line per claim of the module doc: each figure's advantage with its interval, and
    the verdict."""
    table = Table(
        "orderings",
        "The paper's orderings, checked",
        ["ordering", "runs", "advantage of the first [95 % interval]", "verdict"],
        paper_columns=["ordering", "paper"],
        note="advantage: the first row's lead (Succ points; errors in mm, positive where the first is lower), "
        "paired bootstrap over the shared test sequences, seeds drawn per row; found: every interval above 0 "
        "(Succ above 20 points for 'far ahead'); reversed: one below 0; not resolved: otherwise.",
    )
    for claim, (m1, v1), (m2, v2), keys, margin, published in CLAIMS:
        table.paper_rows.append([claim, published])
        a, b = _find(rows, m1, v1), _find(rows, m2, v2)
        if a is None or b is None:
            table.rows.append([claim, "-", f"not measured (needs a {m1} {v1} and a {m2} {v2} evaluation)", "-"])
            continue
        runs = f"{a.run} / {b.run}"
        reason = why_not_comparable(a, b, reference)
        if reason is None:
            try:
                leads = {k: advantage(a, b, k) for k in keys}
            except ValueError as exc:
                reason = str(exc)
        if reason is not None:
            table.rows.append([claim, runs, f"not compared: {reason}", "not compared"])
            continue
        verdicts = [verdict(e, margin if k == SUCC else 0.0) for k, e in leads.items()]
        overall = (
            "found" if all(v == "found" for v in verdicts) else "reversed" if "reversed" in verdicts else "not resolved"
        )
        measured = "; ".join(_describe(e, k) for k, e in leads.items())
        table.rows.append([claim, runs, measured, overall])
    return table
