"""KinPoly-v: the estimator, the frame the teacher tracks, supervised training at visited states,
closed-loop evaluation and the CLI.

Real renders (tiny), real MuJoCo, the real tracking teacher; a few epochs only.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from simxr_bench.checkpoint import load_checkpoint, save_checkpoint
from simxr_bench.policies.kinpoly_v.config import KinPolyVConfig
from simxr_bench.policies.kinpoly_v.model import KinPolyNet
from simxr_bench.policies.kinpoly_v.policy import KinPolyVPolicy
from simxr_bench.policies.kinpoly_v.pose import POSE_DIM, current_pose, next_pose, to_qpos_qvel
from simxr_bench.policies.registry import load_policy, methods
from simxr_bench.policies.simxr.policy import student_inputs
from simxr_bench.report.tables import build_tables, load_results
from simxr_bench.sensors import SensorStream
from simxr_bench.sim.batched import BatchedEnv
from simxr_bench.sim.humanoid import humanoid_for
from simxr_bench.sim.state import SimState
from simxr_bench.teachers.registry import make_teacher
from simxr_bench.train.kinpoly_v import KinPolyTrainConfig, KinPolyVTrainer
from simxr_data.render import RenderConfig, render_dataset
from tests.cli_checks import one_line_error, train_and_eval
from tests.policy_checks import assert_never_reads_the_reference
from tests.simxr_bench.policies.fitting import fixed_batch_losses

torch.set_num_threads(1)
SMALL = KinPolyVConfig(backbone="small", mlp=(64, 64))
TINY_TRAIN = KinPolyTrainConfig(
    epochs=2, num_envs=3, horizon=6, mini_epochs=2, minibatch=8, eval_every=2, checkpoint_every=1, workers=0, replay=64
)
PD_TOL = 1e-5  # rad: teacher's PD targets, built frame against the true reference
RESIDUAL_TOL = 1e-3  # N (body weight ~700 N): teacher's residual force


@pytest.fixture(scope="module")
def network(stream) -> KinPolyVConfig:
    v, h, w = stream.image_shape
    return replace(SMALL, views=v, image_size=(h, w))


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory, stream, network) -> Path:
    run = tmp_path_factory.mktemp("kinpoly") / "run"
    KinPolyVTrainer(stream, network, TINY_TRAIN, run).train()
    return run


def _start(stream: SensorStream, names: list[str], frames: list[int]):
    env = BatchedEnv(len(names), 0, rig=None)
    env.set_clips({n: stream.reference(n) for n in set(names)})
    return env, env.reset(range(len(names)), names, frames)


# ------------------------------------------------------------------ network, pose vector, policy
def test_output_shapes(stream, network):
    torch.manual_seed(0)
    net = KinPolyNet(network)
    v, h, w = stream.image_shape
    out = net.predict(torch.zeros(2, 358), torch.zeros(2, 24), torch.zeros(2, v, h, w, dtype=torch.uint8))
    assert out.shape == (2, POSE_DIM) == (2, 222) and out.abs().max() < 0.1  # starts near "hold the pose"
    blind = KinPolyNet(replace(network, vision=False, headset=False))
    assert blind.encoder is None and blind.predict(torch.zeros(3, 358), None, None).shape == (3, 222)
    assert methods()["kinpoly_v"].build_policy is KinPolyVPolicy
    names = stream.split("all")
    policy = KinPolyVPolicy(net)
    env, step = _start(stream, names, [0, 0, 0])
    with env:
        obs = stream.observe(names, step.frame, step.state)
        poses = policy.predict(student_inputs(policy.network, obs), obs.state)
        frames = policy.reference_frames(obs, poses)
        act = policy.act(obs)
        one = stream.observe(names[:1], step.frame[:1], step.state.index(slice(0, 1)))
        single = policy.act(
            replace(
                one,
                images=one.images[0],
                headset_pose=one.headset_pose[0],
                headset_velocity=one.headset_velocity[0],
                T_head_headset=one.T_head_headset[0],
                body_weight=one.body_weight[0],
                state=one.state.index(0),
            )
        )
    assert poses.shape == (3, 222) and len(frames) == 3
    f = frames[0]
    assert f.qpos.shape == f.plan_qpos.shape == (76,) and f.qvel.shape == f.qacc.shape == (75,)
    assert f.body_pos.shape == (24, 3) and f.body_rot.shape == (24, 3, 3) and f.headset.shape == (4, 4)
    assert act.pd_targets.shape == (3, 69) and act.residual.shape == (3, 6)
    assert single.pd_targets.shape == (69,) and single.residual.shape == (6,)


def test_pose_vector_is_heading_invariant_and_round_trips(stream):
    names = stream.split("all")
    env, step = _start(stream, names, [2, 4, 6])
    env.close()
    state, ref = step.state, step.ref_next
    vec = next_pose(state, ref.plan_qpos, ref.qvel)
    qpos, qvel = to_qpos_qvel(vec, state)
    assert np.allclose(qpos[:, :3], ref.plan_qpos[:, :3], atol=1e-12)
    assert np.allclose(np.abs((qpos[:, 3:7] * ref.plan_qpos[:, 3:7]).sum(-1)), 1.0, atol=1e-12)
    assert np.allclose(qpos[:, 7:], ref.plan_qpos[:, 7:], atol=1e-9) and np.allclose(qvel, ref.qvel, atol=1e-12)
    assert np.allclose(current_pose(state)[:, 3:], next_pose(state, state.qpos, state.qvel)[:, 3:], atol=1e-9)
    # the world turned about z and shifted: the same numbers
    Rz, shift = Rotation.from_euler("z", 0.9), np.array([0.7, -0.3, 0.0])

    def turn(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q, v = qpos.copy(), qvel.copy()
        q[:, :3] = Rz.apply(qpos[:, :3]) + shift
        q[:, 3:7] = np.roll((Rz * Rotation.from_quat(np.roll(qpos[:, 3:7], -1, axis=1))).as_quat(), 1, axis=1)
        v[:, :3] = Rz.apply(qvel[:, :3])
        return q, v

    R = Rz.as_matrix()
    q_sim, v_sim = turn(state.qpos, state.qvel)
    turned = SimState(
        q_sim, v_sim, state.body_pos @ R.T + shift, R @ state.body_rot, state.body_linvel @ R.T, state.body_angvel @ R.T
    )
    assert np.allclose(next_pose(turned, *turn(ref.plan_qpos, ref.qvel)), vec, atol=1e-9)


def test_a_perfect_prediction_gives_the_teachers_action_on_the_true_reference(stream):
    """The true next frame as the prediction: the built frame is the reference's plan frame
    (the teacher reads plan_qpos and qvel) and the teacher acts as on the true reference,
    within PD_TOL rad and RESIDUAL_TOL N (the teacher's solver is warm-started and its
    humanoid is rebuilt from the simulated body, so not to the bit)."""
    names = stream.split("all")
    policy = KinPolyVPolicy(KinPolyNet(replace(SMALL, vision=False)))
    env, step = _start(stream, names, [3, 5, 7])
    with env:
        for _ in range(3):
            obs = stream.observe(names, step.frame, step.state, with_images=False)
            frames = policy.reference_frames(obs, next_pose(step.state, step.ref_next.plan_qpos, step.ref_next.qvel))
            action = policy.track(obs, frames)
            for i, name in enumerate(names):
                ref = stream.reference(name)
                true = ref.frame(int(step.frame[i]) + 1)
                assert np.allclose(frames[i].plan_qpos[7:], true.plan_qpos[7:], atol=1e-9)
                assert np.allclose(frames[i].plan_qpos[:3], true.plan_qpos[:3], atol=1e-12)
                assert np.allclose(frames[i].qvel, true.qvel, atol=1e-12)
                assert np.abs(frames[i].body_pos - true.body_pos).max() < 0.03  # the plan grounds the feet
                assert np.abs(frames[i].headset[:3, 3] - true.headset[:3, 3]).max() < 0.01
                teacher = make_teacher("tracking", humanoid_for(ref.skeleton), residual_bound=SMALL.teacher_residual)
                expected = teacher.act(step.state.index(i), true)
                assert np.abs(action.pd_targets[i] - expected.pd_targets).max() < PD_TOL
                assert np.abs(action.residual[i] - expected.residual).max() < RESIDUAL_TOL
            step = env.step(action.pd_targets, action.residual)


def test_kinpoly_v_never_reads_the_reference(stream, network):
    """Perturbing everything of the reference but its start leaves the actions unchanged."""
    torch.manual_seed(0)
    assert_never_reads_the_reference(stream, KinPolyVPolicy(KinPolyNet(network)))


# ------------------------------------------------------------------ training
def test_a_few_steps_on_a_fixed_batch_lower_the_loss(tmp_path, stream, network):
    cfg = replace(TINY_TRAIN, replay=0)  # 2 passes of 3 minibatches per update
    trainer = KinPolyVTrainer(stream, network, cfg, tmp_path / "run")
    data, first, last = fixed_batch_losses(trainer, 12)
    assert data["label"].shape == (6, 3, 444) and np.isfinite(data["label"]).all()
    assert last < 0.5 * first
    assert set(trainer.last_terms) == {"root_position", "root_rotation", "joint_rotation", "velocity", "body_position"}


def test_resume_gives_the_same_weights_as_an_uninterrupted_run(tmp_path, stream, network, trained_run):
    part = tmp_path / "part"
    KinPolyVTrainer(stream, network, replace(TINY_TRAIN, epochs=1), part).train()
    assert load_checkpoint(part).epoch == 1
    with pytest.raises(Exception, match="other settings"):
        KinPolyVTrainer(stream, network, replace(TINY_TRAIN, body_position_weight=1.0), part)
    resumed = KinPolyVTrainer(stream, network, TINY_TRAIN, part)
    assert resumed.epoch == 1
    resumed.train()
    a, b = load_checkpoint(part, "kinpoly_v"), load_checkpoint(trained_run, "kinpoly_v")
    assert a.epoch == b.epoch == 2 and a.samples == b.samples
    for key in b.model:
        if key.endswith("norm.mean"):
            # the float64 running mean of the proprioceptive features can differ in its last bit
            # (seen: 8e-19) between an uninterrupted and a resumed run, below what float32 carries
            assert torch.allclose(a.model[key], b.model[key], rtol=1e-12, atol=1e-15), key
        else:
            assert torch.equal(a.model[key], b.model[key]), key
    assert [h["loss"] for h in a.history] == [h["loss"] for h in b.history]


def test_run_folder(trained_run):
    assert {p.name for p in trained_run.iterdir()} >= {"checkpoint.pt", "config.json", "log.jsonl", "curve.png"}
    log = [json.loads(line) for line in (trained_run / "log.jsonl").read_text().splitlines()]
    assert [e["epoch"] for e in log] == [1, 2] and "train_succ" in log[1] and "loss_body_position" in log[0]
    config = json.loads((trained_run / "config.json").read_text())
    assert config["method"] == "kinpoly_v" and config["train"]["root_position_weight"] == 50.0
    ckpt = load_checkpoint(trained_run, "kinpoly_v")
    assert ckpt.rig == "quest2" and ckpt.config["teacher_residual"] == 0.3 and ckpt.replay["size"] == 36
    policy, _ = load_policy(trained_run)
    assert isinstance(policy, KinPolyVPolicy) and policy.name == "kinpoly_v"


# ------------------------------------------------------------------ CLI, report, bad input
def test_cli_train_eval_and_report(tmp_path, quest_dir):
    run, out = tmp_path / "cli_run", tmp_path / "kinpoly.json"
    trained, _ = train_and_eval("kinpoly-v", quest_dir, run, out, "--envs", "3")
    assert "parameters" in trained and json.loads((run / "config.json").read_text())["network"]["vision"] is False
    table = json.loads(out.read_text())
    assert table["format"] == "simxr-eval" and table["method"] == "kinpoly_v" and table["model"]["physics"] is True
    row = next(r for r in table["rows"] if (r["label"], r["scoring"], r["joints"]) == ("all", "until fall", 11))
    for key in ("succ", "g_mpjpe", "mpjpe", "pa_mpjpe", "acc", "vel"):
        assert np.isfinite(row[key]), key
    t2 = next(t for t in build_tables(load_results([out])) if t.key == "table2")
    assert [dict(zip(t2.columns, r))["method"] for r in t2.rows] == ["kinpoly_v"]
    assert dict(zip(t2.columns, t2.rows[0]))["variant"] == "no vision"


def test_bad_inputs(tmp_path, quest_dir, trained_run):
    base = ["eval", "kinpoly-v", "--dataset", str(quest_dir), "--workers", "0", "--quiet"]
    ckpt = load_checkpoint(trained_run)
    other = replace(ckpt, method="simxr")
    save_checkpoint(tmp_path / "simxr_run", other)
    assert "holds a 'simxr' model, not 'kinpoly_v'" in one_line_error(
        [*base, "--checkpoint", str(tmp_path / "simxr_run")]
    )
    assert "not found" in one_line_error([*base, "--checkpoint", str(tmp_path / "nothing")])
    save_checkpoint(tmp_path / "aria_run", replace(ckpt, rig="aria"))
    line = one_line_error([*base, "--checkpoint", str(tmp_path / "aria_run")])
    assert "quest2" in line and "aria" in line
    one = tmp_path / "one"
    render_dataset(RenderConfig(out=one, sequences=1, frames_per_sequence=4, render_size=(160, 120), progress=False))
    empty = "train" if SensorStream(one).split("test") else "test"
    line = one_line_error(
        [
            "eval",
            "kinpoly-v",
            "--checkpoint",
            str(trained_run),
            "--dataset",
            str(one),
            "--split",
            empty,
            "--workers",
            "0",
            "--quiet",
        ]
    )
    assert "split" in line
