"""The residual imitator's hard negatives: its pass over the training clips agrees with the
imitation table, the failed clips draw the episode starts, and a resumed run keeps them."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from simxr_bench.eval.imitation import ImitatorSpec, evaluate_imitator
from simxr_bench.rollout.sampler import SequenceSampler
from simxr_bench.teachers.residual.checkpoint import ResidualCheckpoint
from simxr_bench.teachers.residual.config import RESIDUAL_PPO, ResidualConfig, ResidualTraining
from simxr_bench.teachers.residual.evaluation import TrainingSetEvaluator
from simxr_bench.teachers.residual.trainer import ResidualTrainer, prepare_references
from simxr_data.builtin.generator import generate_clip

# Without residual force the tracking controller keeps the arm motions up and lets the
# walk and the jog fall (docs/simulation.md): a set with passes and failures.
CLIPS = {a: generate_clip(a, seed=0, duration=2.0) for a in ("walk", "wave", "jog", "arm_raise")}
NO_RESIDUAL = ResidualConfig(hidden=(16,), residual_bound=0.0)


def test_sampler_keeps_a_uniform_share():
    sampler = SequenceSampler(["a", "b", "c", "d"], uniform_share=0.4)
    assert np.allclose(sampler.probabilities(), 0.25)
    sampler.update(["b", "b", "c"])
    assert np.allclose(sampler.probabilities(), [0.1, 0.1 + 0.6 * 2 / 3, 0.1 + 0.6 / 3, 0.1])
    assert np.allclose(SequenceSampler(["a", "b"], uniform_share=0.0).probabilities(), 0.5)
    with pytest.raises(ValueError, match="uniform_share"):
        SequenceSampler(["a"], uniform_share=1.5)


def test_the_pass_fails_the_clips_the_imitation_table_fails():
    """The untrained imitator is the tracking controller: its pass (in batches of 3, so one
    batch is short) fails exactly the clips SimXR's rule fails in the table."""
    refs = prepare_references(CLIPS)
    evaluator = TrainingSetEvaluator(NO_RESIDUAL, refs, batch=3)
    try:
        result = evaluator.run(ResidualCheckpoint.fresh(NO_RESIDUAL).model)
        again = evaluator.run(ResidualCheckpoint.fresh(NO_RESIDUAL).model)
    finally:
        evaluator.close()
    table = evaluate_imitator(CLIPS.items(), ImitatorSpec("tracking", 0.0), workers=1, progress=False)
    failed = sorted(table.failures)
    assert result.failed == failed == again.failed
    assert 0 < len(failed) < len(CLIPS) and result.clips == len(CLIPS)
    assert result.success == pytest.approx(1 - len(failed) / len(CLIPS))


@pytest.fixture(scope="module")
def mined(tmp_path_factory):
    """Two iterations with a pass after each: the failures go to the checkpoint."""
    ppo = replace(RESIDUAL_PPO, iterations=2, num_envs=4, workers=0, steps_per_env=4, epochs=1, minibatch=8)
    training = ResidualTraining(ppo, critic_warmup=1, eval_every=1, hard_share=1.0)
    trainer = ResidualTrainer(CLIPS, training, NO_RESIDUAL)
    ckpt = trainer.train()
    return trainer, ckpt, ckpt.save(tmp_path_factory.mktemp("mined") / "residual.pt"), training


def test_failed_clips_are_counted_and_draw_the_starts(mined):
    trainer, ckpt, _, _ = mined
    failed = {n for n, c in ckpt.failures.items() if c == 2}
    assert failed and set(ckpt.failures) == failed  # every pass fails the same clips
    assert [h["failed"] for h in ckpt.history] == [len(failed)] * 2
    assert all(h["train_success"] == pytest.approx(1 - len(failed) / len(CLIPS)) for h in ckpt.history)
    names, _ = trainer.starts.draw(40)  # hard_share 1: PHC's rule, only failed clips
    assert set(names) <= failed


def test_a_resumed_run_keeps_the_failures(mined):
    _, ckpt, path, training = mined
    loaded = ResidualCheckpoint.load(path)
    assert loaded.failures == ckpt.failures
    resumed = ResidualTrainer(CLIPS, training, checkpoint=loaded)
    assert dict(zip(resumed.sampler.sequences, resumed.sampler.failures.tolist())) == {
        n: ckpt.failures.get(n, 0) for n in sorted(CLIPS)
    }
    uniform = ResidualTrainer(CLIPS, replace(training, eval_every=0), checkpoint=ResidualCheckpoint.load(path))
    assert uniform.sampler is None and uniform.starts.sampler is None
    resumed.env.close()
    uniform.env.close()


def test_the_command_mines_hard_negatives(tmp_path):
    from click.testing import CliRunner

    from simxr_bench.cli import main
    from simxr_data.importers.import_motions import BuiltinSpec, import_motions

    lib = tmp_path / "lib"
    import_motions("builtin", lib, [], builtin=BuiltinSpec(("walk", "wave"), 1, 0, 2.0), progress=False)
    out = tmp_path / "residual.pt"
    args = ["train", "imitator", "--kind", "residual", "--motions", str(lib), "--split", "all", "--out", str(out)]
    small = ["--iterations", "2", "--envs", "2", "--workers", "0", "--steps", "4", "--critic-warmup", "1", "--quiet"]
    res = CliRunner().invoke(main, [*args, *small, "--residual", "0", "--eval-every", "1", "--hard-share", "1"])
    assert res.exit_code == 0, res.output
    assert "training clips passed 50.0% -> 50.0%" in res.output
    assert list(ResidualCheckpoint.load(out).failures) == ["builtin_walk_0000_000"]
    res = CliRunner().invoke(main, ["train", "imitator", "--motions", str(lib), "--out", str(out), "--eval-every", "5"])
    assert res.exit_code == 2 and "--eval-every: only for --kind residual" in res.output
