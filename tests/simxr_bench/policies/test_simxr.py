"""SimXR: the student network, the sensor stream, DAgger distillation, evaluation and the CLI.

Real renders (tiny), real MuJoCo, the real tracking teacher; a few epochs only.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from torch import nn

from simxr_bench.checkpoint import load_checkpoint, save_checkpoint
from simxr_bench.cli import main as bench_main
from simxr_bench.eval.imitation import ImitatorSpec
from simxr_bench.eval.method import evaluate_method
from simxr_bench.policies.backbones import ResNet18, SiameseEncoder
from simxr_bench.policies.registry import load_policy, methods
from simxr_bench.policies.simxr.config import SimXRConfig
from simxr_bench.policies.simxr.model import SimXRNet, parameter_count
from simxr_bench.policies.simxr.policy import SimXRPolicy
from simxr_bench.rollout.policy import run_policy
from simxr_bench.sensors import SensorStream
from simxr_bench.sim.batched import BatchedEnv
from simxr_bench.sim.success import Termination
from simxr_bench.teachers.registry import make_teacher, teachers
from simxr_bench.train.distill import DistillConfig, DistillTrainer
from simxr_data.render import RenderConfig, render_dataset
from tests.cli_checks import one_line_error, train_and_eval
from tests.policy_checks import assert_never_reads_the_reference
from tests.simxr_bench.policies.fitting import fixed_batch_losses
from tests.simxr_bench.sim.states import turned_bodies

SMALL = SimXRConfig(backbone="small", mlp=(64, 64))
TINY_TRAIN = DistillConfig(
    epochs=2, num_envs=3, horizon=6, mini_epochs=2, minibatch=8, eval_every=2, checkpoint_every=1, workers=0, replay=64
)


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory, stream) -> Path:
    run = tmp_path_factory.mktemp("simxr") / "run"
    DistillTrainer(stream, replace(SMALL, views=4, image_size=stream.image_shape[1:]), TINY_TRAIN, run).train()
    return run


# ------------------------------------------------------------------ network
def test_resnet18_student_has_groupnorm_everywhere_and_paper_shapes():
    net = SimXRNet(SimXRConfig())
    assert not any(isinstance(m, nn.BatchNorm2d) for m in net.modules())
    norms = [m for m in net.encoder.backbone.modules() if isinstance(m, nn.GroupNorm)]
    assert len(norms) == 20 and all(m.num_groups == 32 for m in norms)  # 1 stem + 8 blocks x 2 + 3 downsample
    assert net.encoder.backbone.conv1.in_channels == 1 and net.latent_dim == 4 * 512
    linears = [m for m in net.trunk if isinstance(m, nn.Linear)]
    assert [m.out_features for m in linears] == [2048, 1536, 1024, 1024, 512, 512, 75]
    assert all(isinstance(m, nn.SiLU) for m in net.trunk if not isinstance(m, nn.Linear))
    out, hidden = net(torch.zeros(2, 358), torch.zeros(2, 24), torch.zeros(2, 4, 120, 160, dtype=torch.uint8))
    assert out.shape == (2, 75) and hidden is None
    count, mb = parameter_count(net)
    assert 2e7 < count < 3e7 and mb == pytest.approx(count * 4 / 1e6)


def test_batch_norm_ablation_and_aria_views():
    net = SimXRNet(SimXRConfig(norm="batch", views=2, image_size=(160, 120), residual=False, headset_feature="paper9"))
    assert any(isinstance(m, nn.BatchNorm2d) for m in net.modules())
    assert not any(isinstance(m, nn.GroupNorm) for m in net.modules())
    net.eval()
    out, _ = net(torch.zeros(3, 358), torch.zeros(3, 9), torch.zeros(3, 2, 160, 120, dtype=torch.uint8))
    assert out.shape == (3, 69)


def test_resnet18_matches_torchvision_layout():
    tv = pytest.importorskip("torchvision", exc_type=ImportError)
    ref = tv.models.resnet18(weights=None)
    ref.conv1 = nn.Conv2d(1, 64, 7, 2, 3, bias=False)
    ours = ResNet18(norm="batch").state_dict()
    theirs = {k: v for k, v in ref.state_dict().items() if not k.startswith("fc.")}
    assert {k: tuple(v.shape) for k, v in ours.items()} == {k: tuple(v.shape) for k, v in theirs.items()}


def test_views_share_one_backbone():
    torch.manual_seed(0)
    enc = SiameseEncoder(ResNet18(), views=3).eval()
    assert sum(1 for m in enc.modules() if isinstance(m, ResNet18)) == 1
    imgs = torch.randint(0, 255, (2, 3, 64, 80), dtype=torch.uint8)
    feats = enc(imgs).reshape(2, 3, 512)
    swapped = enc(imgs[:, [2, 0, 1]]).reshape(2, 3, 512)
    assert torch.allclose(swapped, feats[:, [2, 0, 1]], atol=1e-5)  # same weights for every view
    one = enc.backbone(imgs[:, 1:2].float() / 255.0)
    assert torch.allclose(feats[:, 1], one, atol=1e-5)


def test_no_vision_runs_no_backbone_and_gru_keeps_state():
    net = SimXRNet(SimXRConfig(vision=False, mlp=(32,), gru=True, gru_hidden=16))
    assert net.encoder is None
    out, h = net(torch.zeros(2, 358), torch.zeros(2, 24), None)
    assert out.shape == (2, 75) and h.shape == (2, 16)


def test_a_gru_sequence_at_once_is_the_gru_step_by_step():
    """forward_sequence (the MLP on every step at once, the GRU cell in turn, the state zeroed
    where an episode starts) gives what forward gives step by step."""
    torch.manual_seed(0)
    net = SimXRNet(SimXRConfig(vision=False, mlp=(32,), gru=True, gru_hidden=16))
    net.update_normalizers(torch.randn(50, 358), torch.randn(50, 24))
    t, b = 7, 3
    proprio, headset = torch.randn(t, b, 358), torch.randn(t, b, 24)
    latent = torch.zeros(t, b, net.latent_dim)
    first = torch.zeros(t, b, dtype=torch.bool)
    first[4, 1] = True
    with torch.no_grad():
        whole = net.forward_sequence(proprio, headset, latent, first)
        hidden, steps = None, []
        for s in range(t):
            if hidden is not None:
                hidden = hidden * (~first[s]).float()[:, None]
            out, hidden = net(proprio[s], headset[s], None, hidden, latent[s])
            steps.append(out)
    assert whole.shape == (t, b, 75)
    assert torch.allclose(whole, torch.stack(steps), atol=1e-5)
    with pytest.raises(ValueError, match="GRU students"):
        SimXRNet(SimXRConfig(vision=False, mlp=(32,))).forward_sequence(proprio, headset, latent, first)


def test_registry_names_teachers_and_methods():
    assert sorted(teachers()) == ["ppo", "residual", "tracking"]
    assert sorted(methods()) == ["kinpoly_v", "simxr", "unrealego"]
    assert [n for n, m in methods().items() if m.build_policy is None] == ["unrealego"]  # no controller
    assert make_teacher("tracking").name == "tracking"
    with pytest.raises(ValueError, match="unknown teacher"):
        make_teacher("simxr")


# ------------------------------------------------------------------ sensor stream
def test_reference_headset_equals_the_shards_at_every_frame(stream):
    for name in stream.split("all"):
        ref, sens = stream.reference(name), stream.sensors(name)
        err = np.linalg.norm(ref.headset[:, :3, 3] - sens.headset_pose[:, :3, 3], axis=-1)
        assert err.max() < 1e-3, name
        assert np.abs(ref.headset[:, :3, :3] - sens.headset_pose[:, :3, :3]).max() < 1e-6
        assert np.abs(ref.body_pos - sens.joints).max() < 1e-3


def test_observation_is_the_incoming_frame(stream):
    name = stream.split("all")[0]
    ref, sens = stream.reference(name), stream.sensors(name)
    with BatchedEnv(1, 0, rig=None) as env:
        env.set_clips({name: ref})
        step = env.reset([0], [name], [5])
    obs = stream.observe([name], step.frame, step.state)
    assert np.array_equal(obs.images[0], sens.images[6])
    assert np.array_equal(obs.headset_pose[0], sens.headset_pose[6])
    # at rest in the reference's own state, the simulated headset is where the recording put it
    T_sim, _ = obs.simulated_headset()
    assert np.linalg.norm(T_sim[0, :3, 3] - sens.headset_pose[5, :3, 3]) < 1e-6


def test_a_method_never_reads_the_reference(stream):
    """Perturbing everything of the reference but its start leaves the student's actions unchanged."""
    torch.manual_seed(0)
    v, h, w = stream.image_shape
    assert_never_reads_the_reference(stream, SimXRPolicy(SimXRNet(replace(SMALL, views=v, image_size=(h, w)))))


# ------------------------------------------------------------------ distillation
def test_one_epoch_on_a_fixed_batch_lowers_the_loss(tmp_path, stream):
    v, h, w = stream.image_shape
    cfg = replace(TINY_TRAIN, mini_epochs=1, minibatch=18, replay=0)
    trainer = DistillTrainer(stream, replace(SMALL, views=v, image_size=(h, w)), cfg, tmp_path / "run")
    data, first, last = fixed_batch_losses(trainer, 15)
    assert data["label"].shape == (6, 3, 75) and np.isfinite(data["label"]).all()
    assert last < 0.8 * first


def test_resume_gives_the_same_weights_as_an_uninterrupted_run(tmp_path, stream, trained_run):
    v, h, w = stream.image_shape
    student = replace(SMALL, views=v, image_size=(h, w))
    part = tmp_path / "part"
    DistillTrainer(stream, student, replace(TINY_TRAIN, epochs=1), part).train()
    assert load_checkpoint(part).epoch == 1
    with pytest.raises(Exception, match="other settings"):
        DistillTrainer(stream, student, replace(TINY_TRAIN, lr=1e-3), part)
    resumed = DistillTrainer(stream, student, TINY_TRAIN, part)
    assert resumed.epoch == 1
    resumed.train()
    a, b = load_checkpoint(part), load_checkpoint(trained_run)
    assert a.epoch == b.epoch == 2 and a.samples == b.samples
    for key in b.model:
        assert torch.equal(a.model[key], b.model[key]), key
    assert [h["loss"] for h in a.history] == [h["loss"] for h in b.history]


def test_run_folder_holds_checkpoint_log_and_curve(trained_run):
    assert {p.name for p in trained_run.iterdir()} >= {"checkpoint.pt", "config.json", "log.jsonl", "curve.png"}
    log = [json.loads(line) for line in (trained_run / "log.jsonl").read_text().splitlines()]
    assert [e["epoch"] for e in log] == [1, 2] and "train_succ" in log[1]
    ckpt = load_checkpoint(trained_run, "simxr")
    assert ckpt.rig == "quest2" and ckpt.dataset["config_hash"] and ckpt.optimizer and ckpt.sampler["failures"]
    assert ckpt.replay["size"] == 36


# ------------------------------------------------------------------ evaluation
def test_eval_produces_every_column(stream, trained_run):
    policy, _ = load_policy(trained_run)
    table = evaluate_method(stream, policy, stream.split("all"), envs=2, workers=0, progress=False).to_dict()
    labels = {(r["label"], r["scoring"], r["joints"]) for r in table["rows"]}
    assert labels == {
        ("all", "until fall", 11),
        ("all", "PHC", 11),
        ("successful", "until fall", 11),
        ("all", "until fall", 24),
        ("all", "PHC", 24),
    }
    all_phc = next(r for r in table["rows"] if r["scoring"] == "PHC" and r["joints"] == 11)
    assert all_phc["frames"] == sum(e["frames"] - 1 for e in table["episodes"])  # every frame, first dropped
    for key in ("succ", "g_mpjpe", "mpjpe", "pa_mpjpe", "acc", "vel"):
        assert np.isfinite(all_phc[key])
    upper = ["Head", "L_Shoulder", "R_Shoulder", "L_Elbow", "R_Elbow", "L_Wrist", "R_Wrist"]
    assert list(table["per_joint_pa_mpjpe"]) == [*upper, "L_Knee", "R_Knee", "L_Ankle", "R_Ankle"]  # the paper's 11
    assert {"in_frame", "visible", "pa_in_frame", "pa_out_of_frame", "pa_visible", "pa_occluded"} <= set(
        table["in_frame"][0]
    )
    assert table["speed"]["steps_per_second"] > 0


def test_run_policy_scores_falls_both_ways(stream, trained_run):
    policy, _ = load_policy(trained_run)
    names = stream.split("all")
    with BatchedEnv(2, 0, rig=None) as env:
        cont, _ = run_policy(env, stream, policy, names, continue_after_fall=True)
        stop, _ = run_policy(env, stream, policy, names, continue_after_fall=False)
    for c, s in zip(cont, stop):
        assert c.positions.shape[0] == c.frames and c.fall_frame == s.fall_frame
        assert s.positions.shape[0] == (c.frames if s.success else s.fall_frame + 1)
        assert np.allclose(c.until_fall(), s.positions)


# ------------------------------------------------------------------ CLI and bad input
def test_cli_train_and_eval(tmp_path, quest_dir):
    run, out = tmp_path / "cli_run", tmp_path / "table.json"
    trained, evaluated = train_and_eval("simxr", quest_dir, run, out)
    assert "parameters" in trained and json.loads((run / "config.json").read_text())["network"]["vision"] is False
    assert "| all | PHC | 11 |" in evaluated and json.loads(out.read_text())["format"] == "simxr-eval"


def test_eval_bad_inputs(tmp_path, quest_dir, trained_run):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    base = ["eval", "simxr", "--dataset", str(quest_dir), "--workers", "0", "--quiet"]
    assert "not a readable checkpoint" in one_line_error([*base, "--checkpoint", str(bad)])
    assert "not found" in one_line_error([*base, "--checkpoint", str(tmp_path / "nothing")])
    aria = tmp_path / "aria"
    render_dataset(
        RenderConfig(out=aria, rig="aria", sequences=1, frames_per_sequence=4, render_size=(160, 120), progress=False)
    )
    line = one_line_error(["eval", "simxr", "--checkpoint", str(trained_run), "--dataset", str(aria), "--workers", "0"])
    assert "quest2" in line and "aria" in line
    ckpt = load_checkpoint(trained_run)
    ckpt.rig = "aria"
    save_checkpoint(tmp_path / "aria_run", ckpt)
    split = SensorStream(aria).split("test")
    empty = "train" if split else "test"
    line = one_line_error(
        [
            "eval",
            "simxr",
            "--checkpoint",
            str(tmp_path / "aria_run"),
            "--dataset",
            str(aria),
            "--split",
            empty,
            "--workers",
            "0",
        ]
    )
    assert "images" in line or "split" in line


def test_no_distill_trains_the_same_network_with_ppo(tmp_path, stream):
    from simxr_bench.train.ppo_student import RLConfig, StudentPPOTrainer

    v, h, w = stream.image_shape
    student = replace(SMALL, views=v, image_size=(h, w), residual=False)
    cfg = RLConfig(epochs=2, num_envs=2, horizon=6, mini_epochs=2, minibatch=6, eval_every=2, workers=0)
    with pytest.raises(ValueError, match="residual bound"):  # the run's bound, as the distilled students'
        StudentPPOTrainer(stream, replace(student, residual=True, residual_bound=0.5), cfg, tmp_path / "x")
    before = {k: t.clone() for k, t in SimXRNet(student).state_dict().items()}
    StudentPPOTrainer(stream, student, cfg, tmp_path / "rl").train()
    policy, ckpt = load_policy(tmp_path / "rl")
    assert ckpt.epoch == 2 and "critic.net.0.weight" in ckpt.extra
    assert json.loads((tmp_path / "rl" / "config.json").read_text())["objective"] == "ppo"
    assert any(not torch.equal(before[k], ckpt.model[k]) for k in before if "norm" not in k)
    act = policy.act(stream.observe([stream.split("all")[0]], np.array([0]), _reset_state(stream)))
    assert act.pd_targets.shape == (1, 69) and act.residual is None


def test_no_distill_keeps_the_residual_action_and_its_bound(tmp_path, stream):
    from simxr_bench.sim.assistance import wrench_share
    from simxr_bench.train.ppo_student import RLConfig, StudentPPOTrainer

    v, h, w = stream.image_shape
    student = replace(SMALL, views=v, image_size=(h, w), residual=True, residual_bound=0.3)
    cfg = RLConfig(epochs=1, num_envs=2, horizon=6, mini_epochs=1, minibatch=6, eval_every=0, workers=0)
    trainer = StudentPPOTrainer(stream, student, cfg, tmp_path / "rl")
    assert trainer.extra["log_std"][0].shape == (75,)  # the Gaussian covers the residual's six numbers
    trainer.train()
    policy, _ = load_policy(tmp_path / "rl")
    obs = stream.observe([stream.split("all")[0]], np.array([0]), _reset_state(stream))
    act = policy.act(obs)
    assert act.residual.shape == (1, 6)
    assert wrench_share(act.residual, obs.body_weight) <= 0.3 + 1e-9


def _reset_state(stream):
    name = stream.split("all")[0]
    with BatchedEnv(1, 0, rig=None) as env:
        env.set_clips({name: stream.reference(name)})
        return env.reset([0], [name], [0]).state


def test_teacher_imitation_table_on_a_dataset(quest_dir):
    res = CliRunner().invoke(
        bench_main, ["eval", "imitator", "--dataset", str(quest_dir), "--split", "all", "--workers", "1", "--quiet"]
    )
    assert res.exit_code == 0, res.output
    assert "| all | 3 | 69 |" in res.output and "PHC scoring (reset after falls)" in res.output
    res = CliRunner().invoke(bench_main, ["eval", "imitator", "--quiet"])
    assert res.exit_code == 2 and "--motions (a motion library) or --dataset" in res.output


def test_gru_student_trains_on_whole_histories(tmp_path, stream):
    v, h, w = stream.image_shape
    student = replace(SMALL, views=v, image_size=(h, w), vision=False, gru=True, gru_hidden=16)
    trainer = DistillTrainer(stream, student, replace(TINY_TRAIN, epochs=1, eval_every=1), tmp_path / "gru")
    trainer.train()
    policy, ckpt = load_policy(tmp_path / "gru")
    assert ckpt.config["gru"] and policy.model.gru is not None
    state = _reset_state(stream)
    name = stream.split("all")[0]
    a1 = policy.act(stream.observe([name], np.array([0]), state))
    a2 = policy.act(stream.observe([name], np.array([0]), state))
    assert not np.array_equal(a1.pd_targets, a2.pd_targets)  # the hidden state moved on
    policy.reset()
    assert np.array_equal(policy.act(stream.observe([name], np.array([0]), state)).pd_targets, a1.pd_targets)


def test_action_vectors_round_trip_and_ignore_the_worlds_yaw(stream):
    from scipy.spatial.transform import Rotation

    from simxr_bench.policies.action_space import decode, encode

    state = _reset_state(stream)
    rng = np.random.default_rng(0)
    pd = state.qpos[:, 7:] + rng.normal(0, 0.2, (1, 69))
    res = rng.normal(0, 50, (1, 6))
    vec = encode(pd, res, state, np.array([700.0]), True)
    back_pd, back_res = decode(vec, state, np.array([700.0]))
    assert np.allclose(back_pd, pd) and np.allclose(back_res, res)
    # the same body turned about z: the same vector for the force turned with it
    Rz = Rotation.from_euler("z", 1.1).as_matrix()
    turned = turned_bodies(state, Rz)
    res_turned = np.concatenate([res[:, :3] @ Rz.T, res[:, 3:]], axis=-1)
    assert np.allclose(encode(pd, res_turned, turned, np.array([700.0]), True), vec)


def test_headset_feature_is_heading_invariant():
    from scipy.spatial.transform import Rotation

    from simxr_bench.sim.features import headset_tracking_feature

    rng = np.random.default_rng(1)

    def pose(R, p):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, p
        return T

    root_R, root_p = Rotation.random(random_state=2).as_matrix(), rng.normal(size=3)
    sim = pose(Rotation.random(random_state=3).as_matrix(), rng.normal(size=3))
    meas = pose(Rotation.random(random_state=4).as_matrix(), rng.normal(size=3))
    v_sim, v_meas = rng.normal(size=6), rng.normal(size=6)
    f = headset_tracking_feature(root_p, root_R, sim, v_sim, meas, v_meas)
    assert f.shape == (24,)
    Rz = Rotation.from_euler("z", 0.7).as_matrix()
    G = pose(Rz, np.array([0.4, -1.2, 0.0]))  # a turn about z and a horizontal shift of everything

    def vel(v):
        return np.concatenate([Rz @ v[:3], Rz @ v[3:]])

    g = headset_tracking_feature(Rz @ root_p + G[:3, 3], Rz @ root_R, G @ sim, vel(v_sim), G @ meas, vel(v_meas))
    assert np.allclose(f, g)


def test_teacher_mix_drives_with_the_teachers_labels_and_decays(stream):
    names = stream.split("train")[:2]
    teacher = ImitatorSpec("tracking", 0.3)
    term = Termination("head", head_distance=0.25)
    with (
        BatchedEnv(2, 0, rig=None, teacher=teacher, termination=term) as a,
        BatchedEnv(2, 0, rig=None, teacher=teacher, termination=term) as b,
    ):
        for env in (a, b):
            env.set_clips({s: stream.reference(s) for s in names})
        sa, sb = a.reset([0, 1], names, [0, 0]), b.reset([0, 1], names, [0, 0])
        zeros = np.zeros((2, 69))
        for _ in range(5):
            sa = a.step_teacher()
            sb = b.step_labelled(zeros, None, np.array([True, False]))
        assert np.array_equal(sa.state.qpos[0], sb.state.qpos[0])  # driven by its teacher
        assert not np.allclose(sa.state.qpos[1], sb.state.qpos[1])  # driven by the zero action
    trainer = DistillTrainer.__new__(DistillTrainer)
    trainer.config = replace(TINY_TRAIN, teacher_mix=0.8, teacher_mix_epochs=4)
    assert [trainer.teacher_share(e) for e in range(6)] == pytest.approx([0.8, 0.6, 0.4, 0.2, 0.0, 0.0])
    trainer.config = TINY_TRAIN
    assert trainer.teacher_share(0) == 0.0
