"""``simxr-bench report --realism``: the synthetic-versus-real section from a realism JSON."""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from simxr_bench.cli import main as bench_main
from simxr_data.realism.compare import SideStats, compare_sides
from simxr_data.realism.stats import GRADIENT_EDGES, PROFILE_EDGES, STATISTICS
from tests.simxr_bench.report.test_report import _eval


def _side(name: str, kind: str, n: int, scale: float) -> SideStats:
    values = {k: np.linspace(1.0, 2.0, n) * scale for k in STATISTICS}
    return SideStats(
        name,
        kind,
        ("camera-slam-left",) * n,
        values,
        np.ones((n, len(PROFILE_EDGES) - 1)),
        np.full((n, len(GRADIENT_EDGES) - 1), 1 / (len(GRADIENT_EDGES) - 1)),
    )


def test_report_shows_the_realism_section(tmp_path):
    report = compare_sides("data/aria", _side("data/aria", "render", 100, 1.0), [_side("rec.vrs", "vrs", 8, 3.0)])
    realism = tmp_path / "realism.json"
    realism.write_text(json.dumps(report.to_dict()))
    run = tmp_path / "run"
    run.mkdir()
    (run / "test.json").write_text(json.dumps(_eval({}, rig="aria")))
    out = tmp_path / "report"
    res = CliRunner().invoke(
        bench_main, ["report", str(run), "--realism", str(realism), "--out", str(out), "--no-video"]
    )
    assert res.exit_code == 0, res.output
    md, page = (out / "report.md").read_text(), (out / "report.html").read_text()
    assert "## Synthetic against real: image statistics" in md and "<section id='realism'>" in page
    assert "| mean grey level (DN) | 3.15 / 4.50 / 5.85 | 1.05 / 1.50 / 1.95 | 100.0 %, 100.0 % | above |" in md
    assert "0 of 9 statistics covered" in md and "0 of 9 statistics covered" in page
    assert "SimXR" in md  # the rest of the report is there as before


def test_report_refuses_a_bad_realism_file(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "test.json").write_text(json.dumps(_eval({})))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "simxr-eval"}))
    res = CliRunner().invoke(bench_main, ["report", str(run), "--realism", str(bad), "--out", str(tmp_path / "r")])
    assert res.exit_code == 2, res.output
    (line,) = [x for x in res.output.splitlines() if x.startswith("error:")]
    assert "bad.json: not a simxr-data realism file" in line
    assert not (tmp_path / "r" / "report.md").exists()
