"""The warp engine's imitation environment and PPO trainer (simxr_bench.sim.warp_env,
simxr_bench.teachers.ppo.warp_trainer) against the CPU path, on the CPU (Warp compiles its
kernels for it; cached after the first run)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

pytest.importorskip("mujoco_warp")

from simxr_bench.sim.batched import BatchedEnv
from simxr_bench.sim.humanoid import Humanoid
from simxr_bench.sim.spec import SUBSTEPS
from simxr_bench.sim.success import TRAINING_TERMINATION
from simxr_bench.sim.warp_env import WarpImitationEnv
from simxr_bench.sim.warp_physics import warp_spec
from simxr_bench.teachers.ppo.engine import PPOConfig, ppo_trainer
from simxr_bench.teachers.ppo.imitator import PPOImitator
from simxr_bench.teachers.ppo.policy import Checkpoint
from simxr_bench.teachers.ppo.task import step_observation, step_reward
from simxr_bench.teachers.ppo.warp_trainer import warp_observation, warp_reward
from simxr_data.builtin.generator import generate_clip
from simxr_data.errors import InputError
from simxr_data.skeleton import Skeleton

CLIPS = {"walk": generate_clip("walk", seed=1, duration=2.0), "jog": generate_clip("jog", seed=2, duration=2.0)}
STARTS = ([0, 0, 1, 1], [0, 10, 5, 20])  # clip ids (bank order: walk, jog) and frames


@pytest.fixture(scope="module")
def refs():
    return WarpImitationEnv.references_for(CLIPS)


@pytest.fixture(scope="module")
def env(refs):
    return WarpImitationEnv(4, refs, device="cpu")


def test_reset_reads_out_the_reference_and_gives_the_cpu_paths_observation_and_reward(env, refs):
    step = env.reset(torch.arange(4), torch.tensor(STARTS[0]), torch.tensor(STARTS[1]))
    for f in ("body_pos", "body_rot", "body_linvel", "body_angvel"):
        np.testing.assert_allclose(getattr(step.state, f).numpy(), getattr(step.ref, f).numpy(), atol=2e-5)
    cpu = BatchedEnv(4, 0, rig=None, termination=TRAINING_TERMINATION)
    cpu.set_clips(refs)
    names = [env.bank.names[c] for c in STARTS[0]]
    cpu_step = cpu.reset(range(4), names, STARTS[1])
    np.testing.assert_allclose(warp_observation(step).numpy(), step_observation(cpu_step), atol=2e-4)
    np.testing.assert_allclose(warp_reward(step).numpy(), step_reward(cpu_step), atol=1e-4)
    np.testing.assert_allclose(step.ref_next_plan_qpos.numpy(), cpu_step.ref_next.plan_qpos, atol=1e-5)


def test_steps_follow_mujoco_c_and_flag_terminations_and_clip_ends(env, refs):
    """Ten control steps of the plan's next poses, against MuJoCo C with the same (Newton)
    model; then a world pushed off its reference terminates and one at its clip's end is done."""
    step = env.reset(torch.arange(4), torch.tensor(STARTS[0]), torch.tensor(STARTS[1]))
    model = Humanoid.build(None, warp_spec()).model
    datas = []
    for c, f in zip(*STARTS):
        d = mujoco.MjData(model)
        ref = refs[env.bank.names[c]]
        d.qpos[:], d.qvel[:], d.ctrl[:] = ref.qpos[f], ref.qvel[f], ref.qpos[f, 7:]
        mujoco.mj_forward(model, d)
        datas.append(d)
    for _ in range(10):
        targets = step.ref_next_plan_qpos[:, 7:].clone()
        step = env.step(targets)
        for d, t in zip(datas, targets.numpy()):
            d.ctrl[:] = t
            mujoco.mj_step(model, d, SUBSTEPS)
            mujoco.mj_kinematics(model, d)
        body_pos = np.stack([d.xpos[1:] for d in datas])
        np.testing.assert_allclose(step.state.body_pos.numpy(), body_pos, atol=5e-3)
    # open-loop poses (no feedback) let a jogger fall behind: it terminates, and its frame stops there
    running = ~step.done.numpy()
    assert running.sum() >= 3 and torch.equal(step.done, step.terminated)
    np.testing.assert_array_equal(step.frame.numpy()[running], (np.array(STARTS[1]) + 10)[running])
    assert (step.power > 0).all()

    last = int(env.bank.length[1]) - 2  # one step before the jog's end
    step = env.reset(torch.arange(4), torch.tensor([0, 0, 1, 1]), torch.tensor([0, 0, 0, last]))
    targets = step.ref_next_plan_qpos[:, 7:].clone()
    targets[1] += 1.5  # every hinge 1.5 rad off: the body folds, far from its reference
    for _ in range(8):
        step = env.step(targets)
    assert step.terminated.tolist() == [False, True, False, False]
    assert step.done.tolist() == [False, True, False, True]  # world 3: its clip ended
    assert int(step.frame[3]) == last + 1  # a done world's frame stays at its end


def test_bad_input_is_refused(env, refs):
    with pytest.raises(ValueError, match="reset frame"):
        env.reset(torch.tensor([0]), torch.tensor([0]), torch.tensor([int(env.bank.length[0]) - 1]))
    with pytest.raises(ValueError, match="pd_targets must be"):
        env.step(torch.zeros(3, 69))
    clip = CLIPS["walk"]
    other = type(clip)(clip.fps, clip.root_translation, clip.local_quats, Skeleton(Skeleton().offsets * 1.1))
    mixed = {"walk": refs["walk"], **WarpImitationEnv.references_for({"tall": other})}
    with pytest.raises(InputError, match="another skeleton"):
        WarpImitationEnv(2, mixed, device="cpu")
    with pytest.raises(ValueError, match="no workers"):
        PPOConfig(engine="warp", workers=2)


def test_warp_ppo_trains_repeatably_and_its_checkpoint_is_a_teacher(tmp_path, refs):
    cfg = PPOConfig(
        iterations=2, num_envs=4, workers=0, steps_per_env=6, epochs=2, minibatch=8, seed=5, engine="warp", device="cpu"
    )
    first = ppo_trainer(refs, cfg).train(tmp_path / "a.pt")
    second = ppo_trainer(refs, cfg).train(tmp_path / "b.pt")
    a, b = first.model.state_dict(), second.model.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert [h["mean_reward"] for h in first.history] == [h["mean_reward"] for h in second.history]
    ckpt = Checkpoint.load(tmp_path / "a.pt")
    assert ckpt.iteration == 2 and ckpt.history[0]["config"]["engine"] == "warp"
    assert any(not torch.equal(v, ActorCriticInit.state_dict()[k]) for k, v in ckpt.model.state_dict().items())

    # the checkpoint drives the CPU simulator as any PPO teacher does
    cpu = BatchedEnv(1, 0, rig=None)
    cpu.set_clips(refs)
    s = cpu.reset([0], ["walk"], [0])
    imitator = PPOImitator(ckpt)
    action = imitator.act(s.state.index(0), refs["walk"].frame(1))
    assert action.pd_targets.shape == (69,) and np.isfinite(action.pd_targets).all()


class ActorCriticInit:
    """The untrained network of the trainer's seed (weights to compare against)."""

    @staticmethod
    def state_dict():
        from simxr_bench.teachers.ppo.policy import ActorCritic

        torch.manual_seed(5)
        return ActorCritic().state_dict()


def test_cli_refuses_what_the_warp_engine_does_not_do(tmp_path):
    from click.testing import CliRunner

    from simxr_bench.cli import main

    base = ["train", "imitator", "--motions", str(tmp_path), "--out", str(tmp_path / "p.pt")]
    cases = {
        ("--engine", "warp", "--workers", "2"): "no --workers, no --ray",
        ("--device", "cpu"): "--device: only with --engine warp",
        ("--kind", "residual", "--engine", "warp"): "--engine: only for --kind ppo",
    }
    for extra, message in cases.items():
        result = CliRunner().invoke(main, [*base, *extra])
        assert result.exit_code == 2 and message in result.output, result.output
    evaluate = ["eval", "imitator", "--motions", str(tmp_path)]
    cases = {
        ("--engine", "warp"): "--engine warp evaluates a PPO imitator",
        ("--device", "cpu"): "--device: only with --engine warp",
    }
    for extra, message in cases.items():
        result = CliRunner().invoke(main, [*evaluate, *extra])
        assert result.exit_code == 2 and message in result.output, result.output


def test_warp_evaluation_scores_as_the_cpu_rollouts_do_on_the_same_model(tmp_path):
    """The imitation table's episodes on Warp against rollout / rollout_reset_after_fall on
    MuJoCo C with the same (Newton) model: an untrained policy (the plan's poses, nearly)
    falls on both at the same frame, and the errors agree within 1 mm."""
    from simxr_bench.eval.warp_imitation import evaluate_ppo_on_warp
    from simxr_bench.metrics import sequence_errors
    from simxr_bench.rollout.imitator import rollout, rollout_reset_after_fall
    from simxr_bench.sim.env import HumanoidEnv
    from simxr_bench.teachers.ppo.policy import ActorCritic, PolicyConfig

    torch.manual_seed(0)
    config = PolicyConfig(hidden=(32,))
    ckpt = Checkpoint(config, ActorCritic(config))
    env = HumanoidEnv(Humanoid.build(None, warp_spec()), rig="quest2")
    refs = {n: env.reference_for(c, n) for n, c in CLIPS.items()}
    for warp in evaluate_ppo_on_warp(refs, ckpt, "cpu"):
        ref = refs[warp.name]
        cpu = rollout(env, PPOImitator(ckpt, env.humanoid), ref)[1]
        every, resets = rollout_reset_after_fall(env, PPOImitator(ckpt, env.humanoid), ref)
        assert resets >= 1 and not warp.simxr_success and not cpu.simxr_success
        assert (warp.simulated, warp.phc_success) == (cpu.simulated, cpu.phc_success)
        assert np.mean(warp.errors.g_mpjpe) == pytest.approx(np.mean(cpu.errors.g_mpjpe), abs=1.0)  # mm
        phc = sequence_errors(every, ref.body_pos)
        assert np.mean(warp.errors_phc.g_mpjpe) == pytest.approx(np.mean(phc.g_mpjpe), abs=1.0)
