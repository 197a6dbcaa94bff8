"""Hard-negative mining in DAgger: after an evaluation, a training sequence that failed is drawn
more often than one that passed."""

from __future__ import annotations

from collections import Counter

import pytest

from simxr_bench.policies.simxr.config import SimXRConfig
from simxr_bench.sensors import SensorStream
from simxr_bench.train.distill import DistillConfig, DistillTrainer
from simxr_data.render import RenderConfig, render_dataset


@pytest.fixture(scope="module")
def mixed_stream(tmp_path_factory) -> SensorStream:
    """Seven built-in sequences of 44 frames: an untrained student loses some of them (its body
    sinks or falls behind within the 1.5 s) and keeps up with others (the walk, at this seed)."""
    out = tmp_path_factory.mktemp("hard") / "data"
    render_dataset(
        RenderConfig(
            out=out, sequences=7, frames_per_sequence=44, render_size=(80, 60), output_size=(80, 60), progress=False
        )
    )
    return SensorStream(out)


def test_failed_sequences_get_a_higher_sampling_weight(tmp_path, mixed_stream):
    v, h, w = mixed_stream.image_shape
    student = SimXRConfig(backbone="small", mlp=(32,), vision=False, views=v, image_size=(h, w))
    cfg = DistillConfig(
        epochs=1, num_envs=2, horizon=4, mini_epochs=1, minibatch=8, eval_every=1, checkpoint_every=1, workers=0
    )
    trainer = DistillTrainer(mixed_stream, student, cfg, tmp_path / "run")
    before = trainer.sampler.probabilities().copy()
    trainer.train()
    (log,) = trainer.history
    sampler = trainer.sampler
    failed = [s for s, n in zip(sampler.sequences, sampler.failures) if n > 0]
    passed = [s for s in sampler.sequences if s not in failed]
    assert failed and passed, (failed, passed)  # the dataset is chosen to give both
    assert log["failed"] == len(failed)
    assert before.min() == before.max()  # uniform before any evaluation
    p = dict(zip(sampler.sequences, sampler.probabilities()))
    assert min(p[s] for s in failed) > max(p[s] for s in passed)
    # the episodes the trainer starts come from the failed sequences
    draws = Counter(trainer._draw((99, "start", i))[0] for i in range(400))
    assert sum(draws[s] for s in failed) > sum(draws[s] for s in passed)
    assert sum(draws[s] for s in passed) == 0  # PHC's rule: only failures are drawn while any exists


def test_a_sampled_evaluation_runs_a_seeded_draw_and_mines_only_what_it_ran(tmp_path, mixed_stream):
    v, h, w = mixed_stream.image_shape
    student = SimXRConfig(backbone="small", mlp=(32,), vision=False, views=v, image_size=(h, w))
    cfg = DistillConfig(
        epochs=1,
        num_envs=2,
        horizon=4,
        mini_epochs=1,
        minibatch=8,
        eval_every=1,
        eval_sequences=5,
        checkpoint_every=1,
        workers=0,
    )
    trainer = DistillTrainer(mixed_stream, student, cfg, tmp_path / "run")
    draws = {}
    for epoch in range(1, 6):
        trainer.epoch = epoch
        draws[epoch] = trainer.evaluation_sequences()
        assert len(draws[epoch]) == 5 and draws[epoch] == trainer.evaluation_sequences()  # seeded
        assert draws[epoch] == [s for s in trainer.train_seqs if s in draws[epoch]]  # in training order
    assert len({tuple(d) for d in draws.values()}) > 1  # drawn anew at each evaluation
    trainer.epoch = 0
    trainer.train()
    sampler = trainer.sampler
    ran = draws[1]  # the evaluation after the first epoch
    assert all(n == 0 for s, n in zip(sampler.sequences, sampler.failures) if s not in ran)
    assert trainer.history[0]["failed"] == sum(n for s, n in zip(sampler.sequences, sampler.failures) if s in ran)
    assert trainer.history[0]["failed"] > 0  # an untrained student loses some of them
