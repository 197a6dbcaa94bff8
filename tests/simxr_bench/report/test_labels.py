"""Every row states its conditions: residual bound and use, budget, seeds, encoder; unequal rows are
marked; evaluations of other datasets or splits are refused."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from simxr_bench.cli import main as bench_main
from simxr_bench.report.tables import build_tables, load_results
from simxr_data.errors import InputError
from tests.simxr_bench.report.fixtures import eval_file


def _files(tmp_path, n=64):
    rng = np.random.default_rng(0)
    out = []
    for seed in (0, 1):
        out.append(eval_file(tmp_path, "simxr", {"mlp": [512, 256]}, rng.random(n) < 0.8, rng.normal(80, 10, n), seed))
    out.append(eval_file(tmp_path, "simxr", {"vision": False}, rng.random(n) < 0.6, rng.normal(90, 10, n), 0, 600))
    return out


def test_rows_state_assistance_budget_seeds_and_conditions(tmp_path):
    t2 = next(t for t in build_tables(load_results(_files(tmp_path))) if t.key == "table2")
    rows = [dict(zip(t2.columns, r)) for r in t2.rows]
    full, novis = rows
    assert full["seeds"] == 2 and novis["seeds"] == 1
    assert full["residual bound"] == 0.3 and full["residual used"] == "0.050 / 0.200"
    assert full["budget"] == 1200 and full["head"] == "512x256" and full["encoder"] == "end-to-end"
    assert full["conditions"] == "as the table"
    assert novis["conditions"] == "budget 600 (table: 1200)"
    succ = full["Succ (%)"]
    assert succ.low < succ.value < succ.high and succ.high - succ.low < 30
    assert "Residual" in t2.note and "PHC teacher uses none" in t2.note


def test_report_writes_intervals_in_md_and_low_high_columns_in_csv(tmp_path):
    out = tmp_path / "report"
    res = CliRunner().invoke(bench_main, ["report", *map(str, _files(tmp_path / "in")), "--out", str(out)])
    assert res.exit_code == 0, res.output
    with open(out / "table2.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["source"] == "measured"]
    assert float(rows[0]["Succ (%) low"]) < float(rows[0]["Succ (%)"]) < float(rows[0]["Succ (%) high"])
    assert rows[0]["residual bound"] == "0.3" and rows[0]["seeds"] == "2"
    md = (out / "report.md").read_text()
    assert f"{float(rows[0]['Succ (%)']):.1f} [" in md
    assert "residual force" in md and "PHC teacher uses none" in md


def test_report_refuses_other_datasets_and_splits(tmp_path):
    rng = np.random.default_rng(1)
    a = eval_file(tmp_path, "simxr", {}, rng.random(8) < 0.5, rng.normal(80, 5, 8))
    b = eval_file(tmp_path, "simxr", {"vision": False}, rng.random(8) < 0.5, rng.normal(80, 5, 8), config_hash="xyz")
    c = eval_file(tmp_path, "simxr", {"vision": False}, rng.random(8) < 0.5, rng.normal(80, 5, 8), split="train")
    with pytest.raises(InputError, match="compare datasets abc and xyz"):
        load_results([a, b])
    with pytest.raises(InputError, match="compare splits"):
        load_results([a, c])
    res = CliRunner().invoke(bench_main, ["report", str(a), str(c), "--out", str(tmp_path / "r")])
    assert res.exit_code == 2 and len([x for x in res.output.splitlines() if x.startswith("error:")]) == 1
    data = json.loads(a.read_text())
    assert data["assistance"]["residual_bound"] == 0.3
