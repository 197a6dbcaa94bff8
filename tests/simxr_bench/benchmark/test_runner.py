"""``simxr-bench run``: the plan, the resumable runner on real commands, the smoke scale end to end."""

from __future__ import annotations

import dataclasses
import json

import pytest
from click.testing import CliRunner

from simxr_bench.benchmark import benchmark_steps, run_benchmark
from simxr_bench.benchmark.plan import Step, plan
from simxr_bench.benchmark.runner import BenchmarkState, Identity, StepFailed, run_steps, step_threads
from simxr_bench.benchmark.scales import SCALES, SMOKE
from simxr_bench.cli import main as bench_main
from simxr_bench.report.orderings import orderings_table
from simxr_bench.report.tables import group_rows, load_results

TINY = dataclasses.replace(SMOKE, name="tiny", sequences=3, frames=12)


def test_plan_has_every_method_and_ablation_and_orders_its_steps(tmp_path):
    steps = benchmark_steps("small", "quest2", tmp_path)
    names = [s.name for s in steps]
    for run in (
        "simxr",
        "simxr_no_vision",
        "simxr_no_headset",
        "simxr_bn",
        "simxr_ppo",
        "simxr_gru",
        "kinpoly_v",
        "unrealego",
    ):
        assert f"train_{run}" in names and f"eval_{run}" in names
    seen = set()
    for s in steps:  # every step after the steps it needs
        assert set(s.after) <= seen, s.name
        seen.add(s.name)
    ppo = next(s for s in steps if s.name == "train_simxr_ppo")
    assert "--no-distill" in ppo.args and "--teacher-mix" not in ppo.args and "--replay" not in ppo.args
    full = next(s for s in steps if s.name == "train_simxr")
    assert "--teacher-mix" in full.args and "--max-minutes" not in full.args  # wall time never stops a run
    assert steps[-1].name == "report" and set(steps[-1].after) >= {f"eval_{r}" for r in ("simxr", "unrealego")}
    # speed options stay out of what is recorded
    assert all("--workers" not in s.args and "--threads" not in s.args for s in steps)
    assert full.command(2, "cuda")[-4:] == ["--threads", "2", "--device", "cuda"]
    # the render and the report never run beside another step: they get every core
    threads = step_threads(steps, jobs=2, cores=8)
    assert threads["render"] == threads["report"] == 8
    assert {threads[n] for n in names if n not in ("render", "report")} == {4}


def test_paper_scale_states_its_cost_and_needs_a_gpu(tmp_path):
    res = CliRunner().invoke(bench_main, ["run", "--scale", "paper", "--out", str(tmp_path / "b"), "--dry-run"])
    assert res.exit_code == 0, res.output
    assert "1.0e8" in res.output and "GPU" in res.output and "--envs 512" in res.output
    assert not (tmp_path / "b").exists()
    res = CliRunner().invoke(bench_main, ["run", "--scale", "paper", "--out", str(tmp_path / "b")])
    assert res.exit_code == 2 and "needs a GPU" in res.output
    assert set(SCALES) == {"smoke", "small", "paper"}


def test_runner_keeps_finished_steps_refuses_other_settings_and_names_a_failing_step(tmp_path):
    out = tmp_path / "bench"
    out.mkdir()
    steps = [s for s in plan(TINY, "quest2", out) if s.name in ("render", "teacher_test")]
    state = BenchmarkState(out, Identity("tiny", "quest2", 0, None))
    events = []
    times = run_steps(steps, out, state, jobs=2, on_event=lambda kind, s, _: events.append((kind, s.name)))
    assert set(times) == {"render", "teacher_test"} and events[0] == ("start", "render")
    assert json.loads((out / "teacher_test.json").read_text())["format"] == "simxr-imitation"
    assert (out / "logs" / "render.log").read_text().startswith("$ simxr-data render")
    assert "simxr-bench eval imitator" in (out / "commands.sh").read_text()
    # a re-run keeps both
    again = BenchmarkState(out, Identity("tiny", "quest2", 0, None))
    assert run_steps(steps, out, again) == {}
    with pytest.raises(Exception, match="--scale tiny --rig quest2 --seed 0"):
        BenchmarkState(out, Identity("tiny", "quest2", 1, None))
    # a failing step: one line naming it and its log; the steps after it do not run
    bad = Step("broken", "simxr-bench", ("eval", "imitator", "--dataset", str(tmp_path / "nowhere"), "--quiet"))
    after = Step("after", "simxr-bench", ("--help",), after=("broken",))
    with pytest.raises(StepFailed, match=r"step broken failed \(exit 2\): error: .*nowhere.*logs/broken.log"):
        run_steps([bad, after], out, again)
    assert "after" not in again.steps


def test_smoke_benchmark_end_to_end_then_resumes_with_nothing_to_do(tmp_path):
    out = tmp_path / "bench"
    times = run_benchmark("smoke", "quest2", out, jobs=2)
    assert len(times) == len(benchmark_steps("smoke", "quest2", out))
    page = (out / "report" / "report.html").read_text()
    for run in ("simxr_no_vision", "simxr_bn", "simxr_ppo", "simxr_gru", "kinpoly_v", "unrealego"):
        assert run in page, run
    results = load_results(sorted((out / "runs").glob("*/test.json")))
    assert {r.data["method"] for r in results} == {"simxr", "kinpoly_v", "unrealego"}
    table = orderings_table(group_rows(results))
    assert [r[3] for r in table.rows] != ["-"] * 4  # every ordering has its rows
    assert run_benchmark("smoke", "quest2", out, jobs=2) == {}
    res = CliRunner().invoke(bench_main, ["run", "--scale", "small", "--out", str(out)])
    assert res.exit_code == 2 and "--scale smoke" in res.output
