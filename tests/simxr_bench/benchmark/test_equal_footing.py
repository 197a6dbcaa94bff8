"""Equal footing by construction: every distilled run a scale compares has one budget and one set of settings."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from simxr_bench.benchmark import benchmark_steps
from simxr_bench.benchmark.plan import DAGGER_ONLY
from simxr_bench.benchmark.scales import SCALES
from simxr_bench.cli import main as bench_main

# what a variant may change (its own switch), and what only seeds change
VARIANT_FLAGS = {"--no-vision", "--no-headset", "--gru", "--no-distill"}


def _options(args: tuple[str, ...]) -> dict[str, str | None]:
    """``--name value`` pairs (flags: None), past the command's words."""
    out, i = {}, 2
    while i < len(args):
        name = args[i]
        value = args[i + 1] if i + 1 < len(args) and not args[i + 1].startswith("--") else None
        out[name] = value
        i += 2 if value is not None else 1
    return out


@pytest.mark.parametrize("scale", ["small", "smoke", "paper"])
def test_every_distilled_run_has_the_same_budget_and_settings(tmp_path, scale):
    steps = benchmark_steps(scale, "quest2", tmp_path)
    distilled = [s for s in steps if s.kind == "train" and s.args[1] in ("simxr", "kinpoly-v")]
    assert len(distilled) >= 7 * SCALES[scale].seeds
    shared = None
    for step in distilled:
        opts = _options(step.args)
        assert opts["--samples"] == str(SCALES[scale].budget), step.name
        assert "--max-minutes" not in opts and "--epochs" not in opts, step.name
        kept = {
            k: v
            for k, v in opts.items()
            if k not in VARIANT_FLAGS | {"--out", "--seed", "--norm", "--encoder", "--encoder-latent"}
            and not (k in DAGGER_ONLY)
        }
        shared = shared or kept
        assert kept == shared, step.name
        if SCALES[scale].encoder is not None and "--no-vision" not in opts:  # one frozen encoder per norm
            norm = opts.get("--norm", "group")
            assert opts["--encoder"] == str(tmp_path / ("encoder_bn" if norm == "batch" else "encoder")), step.name
            assert opts.get("--encoder-latent", "features") == SCALES[scale].encoder_latent, step.name
        if "--no-distill" in opts:  # the PPO ablation: the same residual bound, no DAgger-only options
            assert not set(opts) & set(DAGGER_ONLY)
        else:
            full = _options(next(s for s in distilled if s.name == "train_simxr").args)
            assert {k: opts.get(k) for k in DAGGER_ONLY} == {k: full.get(k) for k in DAGGER_ONLY}, step.name
    seeds = {}
    for step in distilled:  # every run has the scale's seeds, the same for every run
        run = step.name.removeprefix("train_").split("_seed")[0]
        seeds.setdefault(run, set()).add(_options(step.args)["--seed"])
    assert len({frozenset(v) for v in seeds.values()}) == 1
    assert len(next(iter(seeds.values()))) == SCALES[scale].seeds


def test_small_scale_has_power():
    small = SCALES["small"]
    assert small.seeds >= 2
    assert round(0.2 * small.sequences) >= 128  # the 8:2 split's test sequences
    assert "--teacher-mix-samples" in small.distill and "--teacher-mix-epochs" not in small.distill


def test_run_seeds_option_adds_runs(tmp_path):
    res = CliRunner().invoke(
        bench_main, ["run", "--scale", "smoke", "--seeds", "2", "--out", str(tmp_path / "b"), "--dry-run"]
    )
    assert res.exit_code == 0, res.output
    assert "--seed 1" in res.output and "runs/simxr_seed1" in res.output


def test_the_plan_runs_the_orderings_rows_first_with_all_their_seeds(tmp_path):
    """A benchmark cut short has its claims' rows complete: the encoders and the teacher's
    test table come before every run, each run's seeds follow one another, the runs the
    report's orderings compare precede the others, and the training split's teacher table
    comes last before the report."""
    names = [s.name for s in benchmark_steps("small", "quest2", tmp_path)]
    trains = [n for n in names if n.startswith("train_") and not n.startswith("train_encoder")]
    assert names[:4] == ["render", "train_encoder", "train_encoder_bn", "teacher_test"]
    assert names[-2:] == ["teacher_train", "report"]
    assert trains[:10] == [
        f"train_{run}{seed}"
        for run in ("simxr", "simxr_no_vision", "kinpoly_v", "simxr_ppo", "simxr_bn")
        for seed in ("", "_seed1")
    ]
    assert {t.removesuffix("_seed1") for t in trains[10:]} == {
        "train_simxr_no_headset",
        "train_simxr_gru",
        "train_unrealego",
    }
    for train in trains:  # each evaluation right after its training
        assert names[names.index(train) + 1] == "eval_" + train.removeprefix("train_")
