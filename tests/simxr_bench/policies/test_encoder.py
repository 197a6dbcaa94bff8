"""The pose-pretrained encoder: training on the training split, its file, the CLI; the students' new fields.

A real tiny render (the session's ``quest_dir``), real training, a few epochs only.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from simxr_bench.checkpoint import load_checkpoint, save_checkpoint
from simxr_bench.cli import main as bench_main
from simxr_bench.policies.backbones import KeypointCNN, SpatialSoftmax
from simxr_bench.policies.encoder import EncoderConfig, PoseEncoderNet, load_encoder
from simxr_bench.policies.kinpoly_v.config import KinPolyVConfig
from simxr_bench.policies.simxr.config import CPU_MLP, PAPER_MLP, SimXRConfig, parse_mlp
from simxr_bench.policies.simxr.model import SimXRNet
from simxr_bench.train.distill import DistillConfig, DistillTrainer
from simxr_bench.train.encoder import EncoderTrainConfig, train_encoder
from simxr_data.errors import InputError
from simxr_data.skeleton import JOINT_NAMES

TRAIN = EncoderTrainConfig(epochs=2, patience=1, batch=16, lrs=(1e-3, 3e-3), validation=0.5, frame_stride=2)


@pytest.fixture(scope="module")
def net_config(stream) -> EncoderConfig:
    v, h, w = stream.image_shape
    return EncoderConfig(views=v, image_size=(h, w), backbone="small")


@pytest.fixture(scope="module")
def trained(tmp_path_factory, stream, net_config):
    return train_encoder(stream, net_config, TRAIN, tmp_path_factory.mktemp("encoder") / "enc")


def test_encoder_learns_from_the_training_split_only_and_keeps_the_best_validation(stream, trained):
    cfg = trained.encoder.train_config
    fit, val = cfg["fit_sequences"], cfg["validation_sequences"]
    assert sorted(fit + val) == stream.split("train") and fit and val and not set(fit) & set(val)
    assert not set(fit + val) & set(stream.split("test"))
    history = trained.encoder.history
    assert {h["lr"] for h in history} == {1e-3, 3e-3}
    chosen = [h for h in history if h["selected"]]
    assert len(chosen) == 1 and chosen[0]["validation_mpjpe_mm"] == min(h["validation_mpjpe_mm"] for h in history)
    assert trained.validation_mpjpe_mm == pytest.approx(chosen[0]["validation_mpjpe_mm"])
    assert (trained.lr, trained.epoch) == (chosen[0]["lr"], chosen[0]["epoch"])
    assert np.isfinite(trained.mean_pose_mpjpe_mm) and trained.mean_pose_mpjpe_mm > 0
    # per joint, the kept weights' and the mean pose's: their means are the MPJPEs above (0.1 mm rounding)
    joints, mean_pose = trained.validation_joints_mm, trained.mean_pose_joints_mm
    assert list(joints) == list(JOINT_NAMES) == list(mean_pose)
    assert np.mean(list(joints.values())) == pytest.approx(trained.validation_mpjpe_mm, abs=0.1)
    assert np.mean(list(mean_pose.values())) == pytest.approx(trained.mean_pose_mpjpe_mm, abs=0.1)


def test_encoder_file_loads_with_weights_only_and_fits_a_students_backbone(stream, trained, net_config):
    raw = torch.load(trained.encoder.path, map_location="cpu", weights_only=True)  # no code runs on load
    assert raw["method"] == "encoder" and raw["dataset"]["config_hash"] == stream.identity()["config_hash"]
    net = PoseEncoderNet(net_config)
    net.load_state_dict(trained.encoder.state)
    v, h, w = stream.image_shape
    student = SimXRNet(SimXRConfig(views=v, image_size=(h, w), backbone="small", frozen_encoder="0" * 64))
    student.load_frozen_encoder(trained.encoder.backbone_state(), trained.encoder.head_state())
    images = torch.from_numpy(stream.sensors(stream.split("train")[0]).images[:3])
    with torch.no_grad():
        assert torch.equal(student.image_latent(images, 3), net.encoder(images))
    assert not any(p.requires_grad for p in student.encoder.parameters())
    student.train()
    assert not student.encoder.training and student.trunk.training


def test_a_joint_latent_student_reads_the_encoders_joint_estimates_standardised(stream, trained, net_config):
    net = PoseEncoderNet(net_config)
    net.load_state_dict(trained.encoder.state)
    v, h, w = stream.image_shape
    config = SimXRConfig(views=v, image_size=(h, w), backbone="small", frozen_encoder="0" * 64, latent="joints")
    assert config.encoder_kind == "frozen, pose-pretrained, joint estimates"
    student = SimXRNet(config)
    student.load_frozen_encoder(trained.encoder.backbone_state(), trained.encoder.head_state())
    images = torch.from_numpy(stream.sensors(stream.split("train")[0]).images[:5])
    with torch.no_grad():
        joints = net(images)  # [5, 24, 3], headset frame (m)
        latent = student.image_latent(images, 5)
    assert student.latent_dim == 72 and torch.equal(latent, joints.reshape(5, 72))
    student.set_latent_statistics(latent)
    with torch.no_grad():
        standardised = student._normalised(latent)
    assert torch.allclose(standardised.mean(0), torch.zeros(72), atol=1e-2)  # the running norm's prior: 1e-4 frames
    # the trunk reads the standardised estimates: a shift of one joint's estimate moves the action
    proprio = torch.zeros(5, student.proprio_norm.mean.shape[0])
    headset = torch.zeros(5, config.headset_dim)
    with torch.no_grad():
        a, _ = student(proprio, headset, None, latent=latent)
        b, _ = student(proprio, headset, None, latent=latent + 0.1)
    assert not torch.equal(a, b)
    with pytest.raises(ValueError, match="frozen pose-pretrained encoder"):
        SimXRConfig(latent="joints")
    with pytest.raises(ValueError, match="latent must be one of"):
        SimXRConfig(frozen_encoder="0" * 64, latent="pixels")


def test_encoder_cli_reports_validation_and_refuses_other_settings(tmp_path, quest_dir):
    out = tmp_path / "enc"
    args = ["train", "encoder", "--dataset", str(quest_dir), "--out", str(out), "--epochs", "1", "--quiet"]
    args += ["--validation", "0.5", "--frame-stride", "3"]
    res = CliRunner().invoke(bench_main, args)
    assert res.exit_code == 0, res.output
    assert "validation MPJPE" in res.output and "mean pose" in res.output and "SHA-256" in res.output
    assert "wrists L / R" in res.output
    again = CliRunner().invoke(bench_main, args)
    assert again.exit_code == 0 and "already trained" in again.output
    other = CliRunner().invoke(bench_main, [*args, "--lr", "3e-3"])
    assert other.exit_code == 2
    lines = [line for line in other.output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and "checkpoint.pt" in lines[0] and "other settings" in lines[0]


def test_bad_encoder_files_are_one_line_errors(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="not a readable checkpoint"):
        load_encoder(bad)
    with pytest.raises(InputError, match="encoder not found"):
        load_encoder(tmp_path / "none")


def test_mlp_presets_and_the_paper_default():
    assert SimXRConfig().mlp == PAPER_MLP and parse_mlp("paper") == PAPER_MLP
    assert parse_mlp("cpu") == CPU_MLP == (512, 256) and parse_mlp("128,64") == (128, 64)
    for bad in ("", "big", "0,3", "12,x"):
        with pytest.raises(ValueError, match="not an MLP"):
            parse_mlp(bad)


def test_encoder_fields_default_to_end_to_end_and_old_configs_load():
    cfg = SimXRConfig()
    assert (cfg.frozen_encoder, cfg.encoder_kind) == ("", "end-to-end")
    assert replace(cfg, vision=False).encoder_kind == "none"
    assert replace(cfg, frozen_encoder="ab" * 32).encoder_kind == "frozen, pose-pretrained"
    old = {k: v for k, v in cfg.to_dict().items() if k not in ("frozen_encoder", "encoder_kind")}
    assert SimXRConfig.from_dict(old) == cfg
    assert KinPolyVConfig(frozen_encoder="ab" * 32).network().frozen_encoder == "ab" * 32
    with pytest.raises(ValueError, match="needs vision"):
        SimXRConfig(vision=False, frozen_encoder="ab" * 32)


def test_a_run_saved_before_the_encoder_fields_resumes(tmp_path, stream):
    v, h, w = stream.image_shape
    student = SimXRConfig(views=v, image_size=(h, w), backbone="small", mlp=(32,), vision=False)
    cfg = DistillConfig(epochs=1, num_envs=2, horizon=3, mini_epochs=1, minibatch=6, eval_every=0, workers=0)
    run = tmp_path / "run"
    DistillTrainer(stream, student, cfg, run).train()
    ckpt = load_checkpoint(run)
    ckpt.config = {k: v for k, v in ckpt.config.items() if k not in ("frozen_encoder", "encoder_kind")}
    save_checkpoint(run, ckpt)
    resumed = DistillTrainer(stream, student, replace(cfg, epochs=2), run)
    assert resumed.epoch == 1


def test_a_resnet18_encoder_fits_the_papers_student_backbone():
    net = PoseEncoderNet(EncoderConfig(backbone="resnet18"))
    student = SimXRNet(SimXRConfig(backbone="resnet18", frozen_encoder="ab" * 32))
    student.load_frozen_encoder(
        {k[len("encoder.") :]: v for k, v in net.state_dict().items() if k.startswith("encoder.")}
    )
    assert net.latent_dim == student.latent_dim == 4 * 512 and net.head.out_features == 72


def test_the_spatial_softmax_finds_a_peak_where_it_is():
    """One channel peaked at column 7 of 10, row 2 of 8: its keypoint is that pixel's centre on
    the [-1, 1] grid (x right, y down); a flat channel's is the map's centre."""
    maps = torch.zeros(1, 2, 8, 10)
    maps[0, 0, 2, 7] = 50.0
    xy = SpatialSoftmax()(maps)  # [x0, x1, y0, y1]
    assert xy[0, 0].item() == pytest.approx(-1 + 2 * 7 / 9, abs=1e-4)
    assert xy[0, 2].item() == pytest.approx(-1 + 2 * 2 / 7, abs=1e-4)
    assert xy[0, 1].item() == pytest.approx(0.0, abs=1e-6) and xy[0, 3].item() == pytest.approx(0.0, abs=1e-6)


def test_a_keypoint_encoder_fits_a_students_backbone(stream):
    """The keypoint backbone pretrains like the small one and loads into a student whose
    latent is 192 features per view; it moves with what the image shows."""
    v, h, w = stream.image_shape
    net = PoseEncoderNet(EncoderConfig(views=v, image_size=(h, w), backbone="keypoints"))
    student = SimXRNet(SimXRConfig(views=v, image_size=(h, w), backbone="keypoints", frozen_encoder="0" * 64))
    assert student.latent_dim == v * KeypointCNN.features == net.latent_dim
    student.load_frozen_encoder(
        {k[len("encoder.") :]: t for k, t in net.state_dict().items() if k.startswith("encoder.")}
    )
    images = torch.from_numpy(stream.sensors(stream.split("train")[0]).images[:2])
    with torch.no_grad():
        latent = student.image_latent(images, 2)
        assert torch.equal(latent, net.encoder(images)) and latent.shape == (2, v * KeypointCNN.features)
        assert not torch.equal(latent[0], latent[1])
