"""PPO imitator: reward, a tiny deterministic training run, checkpoints, CLI."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from simxr_bench.cli import main
from simxr_bench.sim.env import HumanoidEnv
from simxr_bench.teachers.ppo.imitator import PPOImitator
from simxr_bench.teachers.ppo.policy import ActorCritic, Checkpoint, PolicyConfig, pd_targets
from simxr_bench.teachers.ppo.reward import imitation_reward
from simxr_bench.teachers.ppo.trainer import PPOConfig, PPOTrainer
from simxr_data.builtin.generator import generate_clip
from simxr_data.errors import InputError
from simxr_data.importers.import_motions import BuiltinSpec, import_motions

TINY = PPOConfig(iterations=2, num_envs=2, workers=0, steps_per_env=8, epochs=2, minibatch=8, seed=3)


@pytest.fixture(scope="module")
def clips():
    return {f"walk{s}": generate_clip("walk", seed=s, duration=2.0) for s in range(2)}


def test_reward_terms():
    rng = np.random.default_rng(0)
    pos, vel = rng.normal(size=(24, 3)), rng.normal(size=(24, 3))
    rot = np.tile(np.eye(3), (24, 1, 1))
    assert imitation_reward(pos, rot, vel, vel, pos, rot, vel, vel) == pytest.approx(1.0)
    off = imitation_reward(pos + 0.1, rot, vel, vel, pos, rot, vel, vel)
    assert off == pytest.approx(1.0 - 0.5 + 0.5 * np.exp(-100 * 0.03))
    assert imitation_reward(pos, rot, vel, vel, pos, rot, vel, vel, power=np.array(1000.0)) < 1.0


def test_policy_targets_and_checkpoint(tmp_path):
    cfg = PolicyConfig(hidden=(32,))
    model = ActorCritic(cfg)
    plan = np.zeros(76)
    plan[7:] = 0.3
    assert np.allclose(pd_targets(cfg, np.ones(69), plan), 0.3 + cfg.action_scale)
    assert np.allclose(pd_targets(PolicyConfig(action_mode="absolute"), np.ones(69), plan), np.pi)
    path = Checkpoint(cfg, model, iteration=7).save(tmp_path / "p.pt")
    back = Checkpoint.load(path)
    assert back.iteration == 7 and back.config == cfg
    obs = np.random.default_rng(1).normal(size=(3, cfg.obs_dim)).astype(np.float32)
    assert np.allclose(back.model.act(obs, deterministic=True)[0], model.act(obs, deterministic=True)[0])
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError):
        Checkpoint.load(tmp_path / "junk.pt")
    with pytest.raises(InputError, match="not found"):
        Checkpoint.load(tmp_path / "missing.pt")


def test_tiny_training_is_repeatable(clips, tmp_path):
    runs = []
    for k in range(2):
        ckpt = PPOTrainer(clips, TINY, PolicyConfig(hidden=(64,))).train(tmp_path / f"run{k}.pt")
        runs.append(ckpt)
    a, b = runs
    assert a.iteration == b.iteration == 2 and len(a.history) == 2
    assert [h["mean_reward"] for h in a.history] == [h["mean_reward"] for h in b.history]
    for pa, pb in zip(a.model.parameters(), b.model.parameters()):
        assert torch.equal(pa, pb)
    env = HumanoidEnv()
    ref = env.reference_for(clips["walk0"], "walk0")
    state = env.reset(ref, 0)
    act = PPOImitator.load(tmp_path / "run0.pt").act(state, ref.frame(1))
    assert act.pd_targets.shape == (69,) and act.residual is None
    assert env.step(act.pd_targets).frame == 1


def test_cli_train_and_eval(tmp_path):
    lib = tmp_path / "lib"
    import_motions("builtin", lib, [], builtin=BuiltinSpec(("walk",), 1, 0, 2.0), progress=False)
    ckpt = tmp_path / "ppo.pt"
    runner = CliRunner()
    train = ["train", "imitator", "--library", str(lib), "--split", "all", "--out", str(ckpt)]
    small = ["--envs", "2", "--workers", "0", "--steps", "4", "--quiet"]
    res = runner.invoke(main, [*train, *small, "--iterations", "1"])
    assert res.exit_code == 0, res.output
    assert ckpt.exists() and "1 iterations" in res.output
    quick = ["--iterations", "50", "--minutes", "0.0001"]  # the time is up after the first iteration
    res = runner.invoke(main, [*train, *small, *quick])
    assert res.exit_code == 0 and "1 iterations" in res.output, res.output
    res = runner.invoke(
        main,
        [
            "eval",
            "imitator",
            "--library",
            str(lib),
            "--imitator",
            "ppo",
            "--checkpoint",
            str(ckpt),
            "--workers",
            "1",
            "--quiet",
            "--out",
            str(tmp_path / "t.json"),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "G-MPJPE" in res.output and (tmp_path / "t.json").exists()
    res = runner.invoke(main, ["eval", "imitator", "--library", str(tmp_path / "nope"), "--quiet"])
    assert res.exit_code == 2 and "not a motion library" in res.output


def test_adaptive_step_follows_the_kl_as_rsl_rl_does():
    from simxr_bench.teachers.ppo.algorithm import LR_BOUNDS, adapt_lr

    opt = torch.optim.Adam([torch.nn.Parameter(torch.zeros(1))], lr=1e-3)
    adapt_lr(opt, 0.05, 0.01)  # moved more than twice the target: smaller step
    assert opt.param_groups[0]["lr"] == pytest.approx(1e-3 / 1.5)
    adapt_lr(opt, 0.01, 0.01)  # near the target: unchanged
    assert opt.param_groups[0]["lr"] == pytest.approx(1e-3 / 1.5)
    adapt_lr(opt, 0.001, 0.01)  # far below: larger step
    assert opt.param_groups[0]["lr"] == pytest.approx(1e-3)
    for _ in range(40):
        adapt_lr(opt, 1.0, 0.01)
    assert opt.param_groups[0]["lr"] == LR_BOUNDS[0]


def test_desired_kl_moves_the_step_during_training(clips):
    from dataclasses import replace

    fixed = PPOTrainer(clips, replace(TINY, iterations=1), PolicyConfig(hidden=(32,)))
    fixed.train()
    assert fixed.opt.param_groups[0]["lr"] == TINY.lr
    # a target no update can stay under: every minibatch shrinks the step
    tight = PPOTrainer(clips, replace(TINY, iterations=1, desired_kl=1e-9), PolicyConfig(hidden=(32,)))
    tight.train()
    steps = 2 * -(-TINY.num_envs * TINY.steps_per_env // TINY.minibatch)  # epochs x minibatches
    assert tight.opt.param_groups[0]["lr"] == pytest.approx(max(TINY.lr / 1.5**steps, 1e-6))
