"""``simxr-bench report`` from fixture evaluation files: numbers reproduced, bad input refused."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from simxr_bench.cli import main as bench_main
from simxr_bench.report.tables import JOINTS
from tests.simxr_bench.report.fixtures import report_error

ROW = {
    "label": "all",
    "scoring": "until fall",
    "joints": 11,
    "sequences": 8,
    "frames": 1192,
    "succ": 0.625,
    "g_mpjpe": 71.25,
    "mpjpe": 64.5,
    "pa_mpjpe": 43.75,
    "acc": 6.125,
    "vel": 8.375,
}


def _eval(config: dict, rig: str = "quest2", succ: float = 0.625, objective: str = "dagger", **dataset) -> dict:
    rows = [dict(ROW, succ=succ), dict(ROW, scoring="PHC", frames=1200)]
    return {
        "format": "simxr-eval",
        "version": 1,
        "method": "simxr",
        "source": {
            "checkpoint": "nowhere/checkpoint.pt",
            "split": "test",
            "dataset": {"rig": rig, "root": "ds", **dataset},
        },
        "model": {
            "size_mb": 31.7,
            "physics": True,
            "config": {"backbone": "small", "vision": True, "headset": True, "norm": "group", "gru": False, **config},
            "train_config": {"objective": objective},
        },
        "rows": rows,
        "per_joint_pa_mpjpe": {j: 20.0 + k for k, j in enumerate(JOINTS)},
        "in_frame": [
            {
                "joint": j,
                "in_frame": 0.5,
                "visible": 0.25,
                "pa_in_frame": 30.5,
                "pa_out_of_frame": None,
                "pa_visible": 31.5,
                "pa_occluded": 29.5,
            }
            for j in JOINTS
        ],
        "speed": {"steps_per_second": 100.0, "envs": 8, "policy_share": 0.5},
        "episodes": [],
    }


@pytest.fixture()
def sources(tmp_path) -> list[Path]:
    files = []
    for name, cfg, succ, obj in (
        ("full", {}, 0.625, "dagger"),
        ("novis", {"vision": False}, 0.375, "dagger"),
        ("bn", {"norm": "batch"}, 0.5, "dagger"),
        ("rl", {}, 0.125, "ppo"),
    ):
        run = tmp_path / name
        run.mkdir()
        (run / "test.json").write_text(json.dumps(_eval(cfg, succ=succ, objective=obj)))
        files.append(run)
    teacher = tmp_path / "teacher.json"
    teacher.write_text(
        json.dumps(
            {
                "format": "simxr-imitation",
                "version": 1,
                "imitator": "tracking",
                "source": "ds",
                "rig": "quest2",
                "rows": [
                    {
                        "sequences": 32,
                        "succ_simxr": 1.0,
                        "g_mpjpe": 4.8,
                        "mpjpe": 4.7,
                        "pa_mpjpe": 4.6,
                        "acc": 0.93,
                        "vel": 1.02,
                    }
                ],
            }
        )
    )
    return [*files, teacher]


def test_report_reproduces_the_numbers_in_md_csv_and_html(tmp_path, sources):
    out = tmp_path / "report"
    res = CliRunner().invoke(bench_main, ["report", *map(str, sources), "--out", str(out)])
    assert res.exit_code == 0, res.output
    md, page = (out / "report.md").read_text(), (out / "report.html").read_text()
    for text in (md, page):
        for value in ("62.5", "71.2", "64.5", "43.8", "6.12", "8.38", "37.5", "12.5", "31.7", "4.8", "0.93"):
            assert value in text, value
        for label in ("no vision", "BN", "no distillation (PPO)", "full", "94.3", "59.7", "Table A.1", "Table A.4"):
            assert label in text, label
    with open(out / "table2.csv") as f:
        rows = list(csv.DictReader(f))
    measured = [r for r in rows if r["source"] == "measured"]
    assert [r["variant"] for r in measured] == ["full", "no vision", "BN", "no distillation (PPO)"]
    assert float(measured[0]["G-MPJPE"]) == 71.25 and float(measured[0]["Succ (%)"]) == 62.5
    assert [r["method"] for r in rows if r["source"] == "paper"] == ["UnrealEgo", "KinPoly-v", "SimXR"]
    with open(out / "table4.csv") as f:
        first = next(csv.DictReader(f))
    assert [float(first[j]) for j in JOINTS] == [20.0 + k for k in range(len(JOINTS))]
    assert "<img alt='per_joint_pa_mpjpe' src='data:image/png;base64," in page
    assert {p.name for p in out.iterdir()} >= {
        "report.md",
        "report.html",
        "table2.csv",
        "table5.csv",
        "table_a1.csv",
        "table_a3.csv",
        "table_a4.csv",
    }


def test_adt_evaluations_fill_table3_only(tmp_path):
    real = tmp_path / "adt_run"
    real.mkdir()
    data = _eval({"vision": False}, rig="aria", succ=0.875, source="adt", protocol="real")
    data["source"]["checkpoint"] = "runs/adt_run/checkpoint.pt"
    data["rows"][0] = dict(data["rows"][0], g_mpjpe=93.75, mpjpe=80.625, pa_mpjpe=60.8125, acc=5.875, vel=9.5)
    (real / "test.json").write_text(json.dumps(data))
    synthetic = tmp_path / "aria_render.json"
    synthetic.write_text(json.dumps(_eval({}, rig="aria", source="render")))
    out = tmp_path / "report"
    res = CliRunner().invoke(bench_main, ["report", str(real), str(synthetic), "--out", str(out)])
    assert res.exit_code == 0, res.output
    with open(out / "table3.csv") as f:
        rows = list(csv.DictReader(f))
    measured = [r for r in rows if r["source"] == "measured"]
    assert len(measured) == 1 and measured[0]["run"] == "adt_run" and measured[0]["variant"] == "no vision"
    assert [float(measured[0][c]) for c in ("Succ (%)", "G-MPJPE", "MPJPE", "PA-MPJPE", "acc", "vel")] == [
        87.5,
        93.75,
        80.625,
        60.8125,
        5.875,
        9.5,
    ]
    assert measured[0]["sequences"] == "8" and measured[0]["frames"] == "1192"
    paper = {r["method"]: r for r in rows if r["source"] == "paper"}
    assert list(paper) == ["KinPoly-v", "UnrealEgo", "SimXR (headset-only)", "SimXR"]
    assert float(paper["SimXR"]["G-MPJPE"]) == 67.8 and paper["UnrealEgo"]["Succ (%)"] == ""
    with open(out / "table2.csv") as f:  # the rendered evaluation only
        assert [r["variant"] for r in csv.DictReader(f) if r["source"] == "measured"] == ["full"]
    md, page = (out / "report.md").read_text(), (out / "report.html").read_text()
    for text in (md, page):
        section = text[text.index("Table 3: methods on real data (ADT)") :]
        section = section[: section.index("Table 4")]
        for value in ("87.5", "93.8", "80.6", "60.8", "5.88", "9.50", "67.8", "120.7", "131.5"):
            assert value in section, value
    assert "<section id='table3'>" in page
    notes = [x for x in res.output.splitlines() if x.startswith("note:")]
    assert len(notes) == 2 and all("no trajectories sidecar" in n for n in notes)  # fixtures of old files


def test_report_bad_inputs(tmp_path, sources):
    out = ["--out", str(tmp_path / "r")]
    newer = tmp_path / "newer.json"
    newer.write_text(json.dumps({**_eval({}), "version": 2}))
    assert "version 2" in report_error(["report", str(newer), *out])
    empty = tmp_path / "empty_run"
    empty.mkdir()
    (empty / "checkpoint.pt").write_bytes(b"x")
    assert "holds no evaluation" in report_error(["report", str(empty), *out])
    aria = tmp_path / "aria.json"
    aria.write_text(json.dumps(_eval({}, rig="aria")))
    assert "mix rigs" in report_error(["report", str(sources[0]), str(aria), *out])
    junk = tmp_path / "junk.json"
    junk.write_text("{")
    assert "cannot read" in report_error(["report", str(junk), *out])
    assert "no evaluation given has a trajectories sidecar" in report_error(
        ["report", str(sources[0]), "--sequence", "s1", *out]
    )
