"""Bootstrap intervals against distributions with known answers, and the orderings' three verdicts."""

from __future__ import annotations

import json

import numpy as np
import pytest

from simxr_bench.report.intervals import Estimate, SequenceScores, interval, paired_difference, verdict
from simxr_bench.report.orderings import orderings_table
from simxr_bench.report.tables import group_rows, load_results, reference_row
from tests.simxr_bench.report.fixtures import eval_file


def _scores(values: np.ndarray, counts: np.ndarray | None = None) -> SequenceScores:
    counts = np.ones(len(values)) if counts is None else counts
    names = tuple(f"s{i:03d}" for i in range(len(values)))
    return SequenceScores(names, np.asarray(values, float) * counts, np.asarray(counts, float))


def test_interval_of_a_mean_matches_the_normal_theory():
    rng = np.random.default_rng(1)
    x = rng.normal(10.0, 2.0, size=400)
    e = interval([_scores(x)], resamples=4000)
    assert e.value == pytest.approx(x.mean())
    assert e.half_width == pytest.approx(1.96 * x.std(ddof=1) / np.sqrt(x.size), rel=0.1)
    assert e.low < e.value < e.high


def test_interval_covers_the_true_mean_about_95_percent_of_the_time():
    rng = np.random.default_rng(2)
    hits = 0
    trials = 200
    for t in range(trials):
        x = rng.exponential(3.0, size=128)  # skewed, like per-sequence errors
        e = interval([_scores(x)], resamples=500, seed=t)
        hits += e.low <= 3.0 <= e.high
    assert 0.89 <= hits / trials <= 0.99


def test_interval_is_frame_weighted_and_a_success_rate_has_the_binomial_width():
    sums = np.array([10.0, 30.0])  # 10 frames of 1 mm and 10 of 3 mm, the second in 10 frames
    e = interval([SequenceScores(("a", "b"), sums, np.array([10.0, 10.0]))])
    assert e.value == pytest.approx(2.0)
    succ = np.r_[np.ones(96), np.zeros(32)]  # 75 % of 128 sequences
    e = interval([_scores(succ)], resamples=4000).scaled(100)
    assert e.value == pytest.approx(75.0)
    assert e.half_width == pytest.approx(196 * np.sqrt(0.75 * 0.25 / 128), rel=0.12)  # about 7.5 points


def test_seeds_widen_the_interval_and_a_paired_difference_cancels_shared_difficulty():
    rng = np.random.default_rng(3)
    difficulty = rng.normal(100, 30, size=128)  # per sequence, shared by every method
    a = [_scores(difficulty + rng.normal(0, 1, 128) - 5.0 + shift) for shift in (-3.0, 3.0)]
    b = [_scores(difficulty + rng.normal(0, 1, 128)) for _ in range(2)]
    one = interval(a[:1])
    assert interval(a).half_width > one.half_width * 0.9  # the seeds' spread adds to the sequences'
    d = paired_difference(a, b)
    assert d.value == pytest.approx(-5.0, abs=1.0)
    assert d.half_width < 0.5 * interval(a).half_width  # pairing removes the shared difficulty
    with pytest.raises(ValueError, match="fewer than two"):
        paired_difference([_scores(np.ones(1))], [_scores(np.ones(1))])


def test_verdicts():
    assert verdict(Estimate(3.0, 1.0, 5.0)) == "found"
    assert verdict(Estimate(3.0, -1.0, 5.0)) == "not resolved"
    assert verdict(Estimate(-3.0, -5.0, -1.0)) == "reversed"
    assert verdict(Estimate(25.0, 15.0, 35.0), margin=20.0) == "not resolved"
    assert verdict(Estimate(3.0)) == "not resolved"


def test_orderings_found_not_resolved_and_reversed_on_constructed_files(tmp_path):
    rng = np.random.default_rng(4)
    n = 128
    hard = rng.normal(80.0, 20.0, n)
    wrists = np.random.default_rng(40).normal(60.0, 15.0, n)  # apart: the draws above stay as they were
    files = []
    for seed in (0, 1):
        files += [
            eval_file(tmp_path, "simxr", {}, rng.random(n) < 0.9, hard + rng.normal(0, 1, n), seed, wrists=wrists + 10),
            # clearly worse: found
            eval_file(tmp_path, "kinpoly_v", {}, rng.random(n) < 0.5, hard + 30 + rng.normal(0, 1, n), seed),
            # the same up to noise: not resolved
            # ... but its wrists 10 mm further: the wrist claim is found
            eval_file(
                tmp_path,
                "simxr",
                {"vision": False},
                rng.random(n) < 0.9,
                hard + rng.normal(0, 1, n),
                seed,
                wrists=wrists + 20,
            ),
            # clearly better: reversed
            eval_file(
                tmp_path, "simxr", {"norm": "batch"}, rng.random(n) < 0.99, hard - 20 + rng.normal(0, 1, n), seed
            ),
        ]
    rows = group_rows(load_results(files))
    assert [r.seeds for r in rows] == [2, 2, 2, 2]
    table = orderings_table(rows, reference_row(rows))
    got = {r[0]: r[3] for r in table.rows}
    assert got["vision plus headset ahead of headset only"] == "not resolved"
    assert got["GroupNorm at least as good as BatchNorm"] == "reversed"
    assert got["distillation far ahead of RL from scratch"] == "-"  # no PPO run: not measured
    wrist = next(r for r in table.rows if r[0].startswith("the wrists"))
    assert wrist[3] == "found" and "PA-MPJPE L_Wrist +10" in wrist[2] and "PA-MPJPE R_Wrist +10" in wrist[2]
    first = next(r for r in table.rows if r[0].startswith("SimXR ahead"))
    assert first[3] == "found" and "G-MPJPE +30" in first[2] and "[" in first[2]


def test_orderings_keep_unequal_rows_out(tmp_path):
    rng = np.random.default_rng(5)
    n = 32
    a = eval_file(tmp_path, "simxr", {}, rng.random(n) < 0.9, rng.normal(80, 5, n))
    b = eval_file(tmp_path, "simxr", {"vision": False}, rng.random(n) < 0.5, rng.normal(120, 5, n))
    c = eval_file(tmp_path, "simxr", {"vision": False}, rng.random(n) < 0.5, rng.normal(120, 5, n), seed=1)
    rows = group_rows(load_results([a, b, c]))
    (line,) = [r for r in orderings_table(rows, reference_row(rows)).rows if r[0].startswith("vision")]
    assert line[3] == "not compared" and "1 seeds against 2" in line[2]
    data = json.loads(b.read_text())
    data["source"]["samples"] = 600  # stopped early (--max-minutes)
    b.write_text(json.dumps(data))
    rows = group_rows(load_results([a, b]))
    (line,) = [r for r in orderings_table(rows, reference_row(rows)).rows if r[0].startswith("vision")]
    assert line[3] == "not compared" and "stopped before its budget" in line[2]
