"""The frozen-encoder path: the per-frame latent cache beside a run, its checks, a kill while it is written.

A real tiny render (the session's ``quest_dir``), a real pretrained encoder, real MuJoCo and
the real tracking teacher; a few steps only.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from simxr_bench.checkpoint import load_checkpoint
from simxr_bench.cli import main as bench_main
from simxr_bench.policies.encoder import EncoderConfig
from simxr_bench.policies.kinpoly_v.config import KinPolyVConfig
from simxr_bench.policies.registry import load_policy
from simxr_bench.policies.simxr.config import SimXRConfig
from simxr_bench.policies.simxr.policy import student_inputs
from simxr_bench.sensors import SensorStream
from simxr_bench.sim.batched import BatchedEnv
from simxr_bench.train.distill import DistillConfig, DistillTrainer
from simxr_bench.train.encoder import EncoderTrainConfig, train_encoder
from simxr_bench.train.kinpoly_v import KinPolyTrainConfig, KinPolyVTrainer
from simxr_bench.train.latents import (
    CACHE_FILE,
    CachedLatents,
    compute_latents,
    load_latent_cache,
    save_latent_cache,
)
from simxr_bench.train.ppo_student import RLConfig, StudentPPOTrainer
from simxr_data.errors import InputError
from tests.cli_checks import one_line_error

REPO = Path(__file__).resolve().parents[3]
TINY = DistillConfig(epochs=1, num_envs=2, horizon=4, mini_epochs=1, minibatch=8, eval_every=0, workers=0, replay=32)
ENCODER_TRAIN = EncoderTrainConfig(epochs=1, batch=16, validation=0.5, frame_stride=3)


@pytest.fixture(scope="module")
def stream(quest_dir) -> SensorStream:
    return SensorStream(quest_dir)


def _encoder(stream: SensorStream, out: Path, seed: int = 0):
    v, h, w = stream.image_shape
    net = EncoderConfig(views=v, image_size=(h, w), backbone="small")
    return train_encoder(stream, net, replace(ENCODER_TRAIN, seed=seed), out).encoder


@pytest.fixture(scope="module")
def encoder(tmp_path_factory, stream):
    return _encoder(stream, tmp_path_factory.mktemp("enc") / "enc")


def _student(stream: SensorStream, encoder, latent: str = "features") -> SimXRConfig:
    v, h, w = stream.image_shape
    return SimXRConfig(
        views=v, image_size=(h, w), backbone="small", mlp=(64, 32), frozen_encoder=encoder.sha256, latent=latent
    )


def _train_args(quest_dir: Path, run: Path, encoder_path: Path) -> list[str]:
    return [
        "train",
        "simxr",
        "--dataset",
        str(quest_dir),
        "--out",
        str(run),
        "--encoder",
        str(encoder_path),
        "--mlp",
        "32",
        "--epochs",
        "1",
        "--envs",
        "2",
        "--horizon",
        "3",
        "--minibatch",
        "6",
        "--mini-epochs",
        "1",
        "--eval-every",
        "0",
        "--workers",
        "0",
        "--quiet",
    ]


@pytest.mark.parametrize(
    ("latent", "kind"),
    [("features", "frozen, pose-pretrained"), ("joints", "frozen, pose-pretrained, joint estimates")],
)
def test_frozen_student_trains_over_the_cache_and_acts_alike_from_images(tmp_path, stream, encoder, latent, kind):
    run = tmp_path / "run"
    trainer = DistillTrainer(stream, _student(stream, encoder, latent), TINY, run, encoder)
    assert isinstance(trainer.latents, CachedLatents) and not trainer.latents.needs_images
    table = load_latent_cache(run / CACHE_FILE, stream.identity()["config_hash"], encoder.sha256, trainer.train_seqs)
    direct = compute_latents(stream, trainer.train_seqs, trainer.model.encoder)
    assert np.array_equal(table.latents, direct.latents) and table.frames() == [
        stream.frames(s) for s in trainer.train_seqs
    ]
    before = {k: v.clone() for k, v in trainer.model.encoder.state_dict().items()}
    trainer.train()
    ckpt = load_checkpoint(run)
    for k, v in before.items():
        assert torch.equal(ckpt.model[f"encoder.{k}"], v), k  # frozen: the pretrained weights, untouched
    assert ckpt.config["frozen_encoder"] == encoder.sha256 and ckpt.config["encoder_kind"] == kind
    assert table.dim == (72 if latent == "joints" else trainer.model.encoder.features)
    if latent == "joints":  # standardised by the cached training frames' statistics, kept in the checkpoint
        assert torch.allclose(ckpt.model["latent_norm.mean"], torch.from_numpy(table.latents).double().mean(0))
    # the evaluated policy computes the latent from the images it sees, through the same frozen encoder
    policy, _ = load_policy(run)
    name = trainer.train_seqs[0]
    with BatchedEnv(1, 0, rig=None) as env:
        env.set_clips({name: stream.reference(name)})
        step = env.reset([0], [name], [3])
    obs = stream.observe([name], step.frame, step.state)
    from_images = policy.act_vectors(student_inputs(policy.config, obs))
    cached = trainer.latents.rollout(np.array([0]), np.array([4]))
    from_cache = policy.act_vectors(student_inputs(policy.config, obs, cached))
    assert np.allclose(from_images, from_cache, atol=1e-5)


def test_kinpoly_v_trains_over_the_cache(tmp_path, stream, encoder):
    v, h, w = stream.image_shape
    network = KinPolyVConfig(views=v, image_size=(h, w), backbone="small", mlp=(32,), frozen_encoder=encoder.sha256)
    cfg = KinPolyTrainConfig(**TINY.to_dict())
    trainer = KinPolyVTrainer(stream, network, cfg, tmp_path / "kp", encoder)
    assert isinstance(trainer.latents, CachedLatents)
    trainer.train()
    assert (tmp_path / "kp" / CACHE_FILE).exists() and load_checkpoint(tmp_path / "kp").epoch == 1


def test_cache_refuses_a_changed_encoder_or_dataset_in_one_line(tmp_path, quest_dir, stream, encoder):
    run = tmp_path / "run"
    res = CliRunner().invoke(bench_main, _train_args(quest_dir, run, encoder.path))
    assert res.exit_code == 0, res.output
    assert "frozen, pose-pretrained" in res.output and (run / CACHE_FILE).exists()
    other = _encoder(stream, tmp_path / "other", seed=1)
    assert other.sha256 != encoder.sha256
    line = one_line_error(_train_args(quest_dir, run, other.path))
    assert CACHE_FILE in line and "another encoder" in line and "--out" in line
    # a cache left by a run on another dataset (its header names that dataset's hash)
    table = load_latent_cache(run / CACHE_FILE, stream.identity()["config_hash"], encoder.sha256, stream.split("train"))
    moved = tmp_path / "moved"
    save_latent_cache(moved / CACHE_FILE, table, "0123456789abcdef", encoder.sha256)
    line = one_line_error(_train_args(quest_dir, moved, encoder.path))
    assert CACHE_FILE in line and "another dataset" in line and "0123456789abcdef" in line
    # a cache of the other latent (pooled features) for a student of joint estimates
    line = one_line_error([*_train_args(quest_dir, run, encoder.path), "--encoder-latent", "joints"])
    assert CACHE_FILE in line and "this student takes 72" in line and "--out" in line
    no_encoder = [a for a in _train_args(quest_dir, tmp_path / "e2e", encoder.path) if a != str(encoder.path)]
    no_encoder.remove("--encoder")
    res = CliRunner().invoke(bench_main, [*no_encoder, "--encoder-latent", "joints"])
    assert res.exit_code == 2 and "--encoder-latent joints reads a frozen encoder: give --encoder" in res.output
    with pytest.raises(InputError, match="other sequences"):
        load_latent_cache(run / CACHE_FILE, stream.identity()["config_hash"], encoder.sha256, stream.split("all"))
    # damaged: cut short, or latents that do not match the header's checksum
    (moved / CACHE_FILE).write_bytes((run / CACHE_FILE).read_bytes()[:1000])
    assert "not a readable latent cache" in one_line_error(_train_args(quest_dir, moved, encoder.path))
    with np.load(run / CACHE_FILE) as data:
        header, offsets, latents = str(data["header"]), data["offsets"], data["latents"]
    with open(moved / CACHE_FILE, "wb") as f:
        np.savez(f, latents=latents + np.float32(1.0), offsets=offsets, header=np.array(header))
    assert "is damaged" in one_line_error(_train_args(quest_dir, moved, encoder.path))


KILLED_WRITE = """
import io, os, signal, sys
import numpy as np
from simxr_bench.policies.encoder import load_encoder
from simxr_bench.policies.simxr.config import SimXRConfig
from simxr_bench.sensors import SensorStream
from simxr_bench.train.distill import DistillConfig, DistillTrainer

real_savez = np.savez

def savez_then_die(f, **arrays):  # the real bytes, half of them written, then SIGKILL mid-write
    buf = io.BytesIO()
    real_savez(buf, **arrays)
    f.write(buf.getvalue()[: len(buf.getvalue()) // 2])
    f.flush()
    os.fsync(f.fileno())
    os.kill(os.getpid(), signal.SIGKILL)

np.savez = savez_then_die
dataset, run, enc = sys.argv[1:4]
stream, encoder = SensorStream(dataset), load_encoder(enc)
v, h, w = stream.image_shape
student = SimXRConfig(views=v, image_size=(h, w), backbone="small", mlp=(64, 32), frozen_encoder=encoder.sha256)
cfg = DistillConfig(epochs=1, num_envs=2, horizon=4, mini_epochs=1, minibatch=8, eval_every=0, workers=0, replay=32)
DistillTrainer(stream, student, cfg, run, encoder)
"""


def test_a_kill_while_the_cache_is_written_leaves_none_and_a_rerun_completes(tmp_path, quest_dir, stream, encoder):
    run = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(KILLED_WRITE), str(quest_dir), str(run), str(encoder.path)],
        env=env,
        cwd=REPO,
        capture_output=True,
        timeout=240,
        check=False,
    )
    assert proc.returncode == -9, proc.stderr.decode()[-2000:]
    assert not (run / CACHE_FILE).exists()  # nothing that looks like a cache
    stale = list(run.glob(f".{CACHE_FILE}.*.tmp"))
    assert len(stale) == 1 and stale[0].stat().st_size > 0
    trainer = DistillTrainer(stream, _student(stream, encoder), TINY, run, encoder)  # the re-run
    assert not list(run.glob(f".{CACHE_FILE}.*.tmp"))
    table = load_latent_cache(run / CACHE_FILE, stream.identity()["config_hash"], encoder.sha256, trainer.train_seqs)
    assert np.array_equal(table.latents, compute_latents(stream, trainer.train_seqs, trainer.model.encoder).latents)
    trainer.train()
    assert load_checkpoint(run).epoch == 1


def test_the_no_distillation_ablation_trains_over_the_cache_too(tmp_path, stream, encoder):
    student = replace(_student(stream, encoder), residual=False)
    cfg = RLConfig(epochs=1, num_envs=2, horizon=4, mini_epochs=1, minibatch=4, eval_every=0, workers=0)
    trainer = StudentPPOTrainer(stream, student, cfg, tmp_path / "rl", encoder)
    assert isinstance(trainer.latents, CachedLatents)
    before = {k: v.clone() for k, v in trainer.model.encoder.state_dict().items()}
    trainer.train()
    ckpt = load_checkpoint(tmp_path / "rl")
    assert ckpt.epoch == 1 and all(torch.equal(ckpt.model[f"encoder.{k}"], v) for k, v in before.items())
