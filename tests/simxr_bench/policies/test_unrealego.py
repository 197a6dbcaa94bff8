"""UnrealEgo: heatmap targets, the two networks, both training stages, resuming, the CLI.

Real renders (tiny), real networks (the small backbone), no simulation; a few steps only.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from simxr_bench.checkpoint import TrainingCheckpoint, load_checkpoint, save_checkpoint
from simxr_bench.cli import main as bench_main
from simxr_bench.eval.unrealego import SequenceEstimate
from simxr_bench.policies.backbones import ResNet18
from simxr_bench.policies.simxr.model import parameter_count
from simxr_bench.policies.unrealego.config import UnrealEgoConfig
from simxr_bench.policies.unrealego.data import check_fits, device_joints, load_frames
from simxr_bench.policies.unrealego.heatmaps import (
    gaussian_targets,
    heatmap_peaks,
    heatmap_to_image,
    image_to_heatmap,
    pad_images,
)
from simxr_bench.policies.unrealego.model import HeatmapNet, UnrealEgoNet, pyramid
from simxr_bench.report.tables import build_tables, load_results
from simxr_bench.train.unrealego import (
    UnrealEgoTrainConfig,
    UnrealEgoTrainer,
    choose_heatmap_joints,
)
from simxr_data.errors import InputError
from simxr_data.skeleton import EVAL_JOINT_NAMES, JOINT_INDEX

NEVER_SEEN = ("Chest", "Neck", "Head", "L_Thorax", "L_Shoulder", "R_Thorax", "R_Shoulder")
TINY = UnrealEgoTrainConfig(heatmap_epochs=1, pose_epochs=1, batch=8, frame_stride=2, checkpoint_every=1)


@pytest.fixture(scope="module")
def frames(stream):
    return load_frames(stream, stream.split("train"), TINY.frame_stride)


@pytest.fixture(scope="module")
def network(frames) -> UnrealEgoConfig:
    return UnrealEgoConfig(
        backbone="small", heatmap_joints=choose_heatmap_joints("seen", frames), decoder=(64, 64, 32, 32)
    )


def _trainer(stream, network, frames, run: Path, config: UnrealEgoTrainConfig = TINY) -> UnrealEgoTrainer:
    return UnrealEgoTrainer(stream, network, config, run, frames)


# ------------------------------------------------------------------ targets
def test_heatmap_targets_peak_at_the_shards_projections(frames, network):
    j = list(network.heatmap_joints)
    uv, in_frame = torch.from_numpy(frames.uv[:, :, j]), torch.from_numpy(frames.in_frame[:, :, j])
    targets = gaussian_targets(uv, in_frame, network.heatmap_size, network.sigma)
    assert targets.shape == (len(frames), 4, len(j), 32, 40)
    peak_uv, peak = heatmap_peaks(targets)
    ok = in_frame.numpy()
    assert ok.sum() > 100 and (~ok).sum() > 100
    # in frame: the peak lies on the heatmap pixel nearest the projection (within half a
    # heatmap pixel = 2 image pixels per axis), at least exp(-(0.5^2 + 0.5^2) / 2)
    err = (peak_uv - uv).abs().numpy()[ok]
    assert err.max() <= 2.0 + 1e-4
    assert peak.numpy()[ok].min() >= np.exp(-0.25) - 1e-6 and peak.numpy()[ok].max() <= 1.0
    assert float(targets.numpy()[~ok].max()) == 0.0  # out of frame: no target at all
    # the never-seen joints of this rig got no heatmap
    assert {JOINT_INDEX[n] for n in NEVER_SEEN}.isdisjoint(j) and len(j) == 24 - len(NEVER_SEEN)


def test_heatmap_pixel_convention_is_exact():
    uv = heatmap_to_image(torch.tensor([[[7.0, 5.0]]]))  # the centre of heatmap pixel (x 7, y 5)
    assert torch.allclose(uv, torch.tensor([[[29.5, 21.5]]]))  # covers image pixels 28..31, 20..23
    assert torch.allclose(image_to_heatmap(uv), torch.tensor([[[7.0, 5.0]]]))
    t = gaussian_targets(uv, torch.tensor([[True]]), (32, 40), sigma=1.0)[0, 0]
    assert float(t[5, 7]) == pytest.approx(1.0) and float(t[5, 8]) == pytest.approx(np.exp(-0.5))
    assert float(t[6, 7]) == pytest.approx(np.exp(-0.5)) and float(t.sum()) == pytest.approx(2 * np.pi, rel=1e-3)


# ------------------------------------------------------------------ networks
def test_padding_and_output_shapes(network):
    assert network.padded_size == (128, 160) and network.heatmap_size == (32, 40)
    images = torch.randint(1, 255, (2, 4, 120, 160), dtype=torch.uint8)
    padded = pad_images(images, network.padded_size)
    assert padded.shape == (2, 4, 128, 160) and torch.equal(padded[..., :120, :], images)
    assert int(padded[..., 120:, :].abs().sum()) == 0  # zeros below: no pixel moves
    net = UnrealEgoNet(network).eval()
    with torch.no_grad():
        joints, heatmaps = net(images)
    assert joints.shape == (2, 24, 3) and heatmaps.shape == (2, 4, network.num_heatmaps, 32, 40)
    with pytest.raises(ValueError, match="built for"):
        net(torch.zeros(1, 4, 128, 160, dtype=torch.uint8))
    # Aria: two upright 120x160 portrait views, padded 160x128, 40x32 heatmaps
    aria = UnrealEgoConfig(views=2, image_size=(160, 120), backbone="small", heatmap_joints=(16, 17, 21))
    assert aria.padded_size == (160, 128) and aria.heatmap_size == (40, 32)
    with torch.no_grad():
        out = HeatmapNet(aria).eval()(torch.zeros(1, 2, 160, 120, dtype=torch.uint8))
    assert out.shape == (1, 2, 3, 40, 32)
    # the paper's variant: a one-channel ResNet-18 whose skips line up at 128x160, SimXR's widths
    feats = pyramid(ResNet18("batch").eval(), torch.zeros(1, 1, 128, 160))
    assert [tuple(f.shape[1:]) for f in feats] == [(64, 32, 40), (128, 16, 20), (256, 8, 10), (512, 4, 5)]
    paper = UnrealEgoConfig()
    assert paper.decoder_widths == (2048, 2048, 1024, 1024) and paper.num_heatmaps == 22
    _, mb = parameter_count(UnrealEgoNet(paper))
    assert 450 < mb < 650  # the paper's UnrealEgo: 554.5 MB


# ------------------------------------------------------------------ training stages
def test_a_few_heatmap_steps_lower_the_loss_on_a_fixed_batch(stream, network, frames, tmp_path):
    trainer = _trainer(stream, network, frames, tmp_path / "run")
    batch = trainer.tensors(np.arange(8))
    zero = float((batch["targets"] ** 2).mean())  # the loss of all-zero heatmaps, near where training starts
    losses = [trainer.heatmap_step(batch)["loss"] for _ in range(12)]
    assert losses[-1] < losses[0] and losses[-1] < 0.97 * zero, (zero, losses)


def test_a_few_pose_steps_lower_the_loss_with_stage_1_frozen(stream, network, frames, tmp_path):
    trainer = _trainer(stream, network, frames, tmp_path / "run")
    trainer.begin_pose_stage()
    before = {k: v.clone() for k, v in trainer.model.heatmap.state_dict().items()}
    assert not any(p.requires_grad for p in trainer.model.heatmap.parameters())
    assert torch.allclose(trainer.model.autoencoder.mean_pose, torch.from_numpy(frames.joints.mean(0)))
    batch = trainer.tensors(np.arange(8))
    logs = [trainer.pose_step(batch) for _ in range(6)]
    assert logs[-1]["loss"] < logs[0]["loss"], [g["loss"] for g in logs]
    after = trainer.model.heatmap.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)  # weights and batch-norm statistics


def test_resume_gives_the_uninterrupted_weights(stream, network, frames, tmp_path):
    whole = _trainer(stream, network, frames, tmp_path / "whole").train()
    assert [h["stage"] for h in whole.history] == ["heatmap", "pose"]
    for _ in range(2):  # stopped mid stage 1, then mid stage 2 (3 steps per epoch)
        _trainer(stream, network, frames, tmp_path / "parts").train(max_steps=2)
    resumed = _trainer(stream, network, frames, tmp_path / "parts")
    assert (resumed.stage, resumed.steps) == (1, 4)
    parts = resumed.train()
    assert set(whole.model) == set(parts.model)
    assert all(torch.equal(whole.model[k], parts.model[k]) for k in whole.model)
    assert [h["loss"] for h in whole.history] == [h["loss"] for h in parts.history]


# ------------------------------------------------------------------ evaluation and CLI
def test_device_and_global_joints_round_trip(stream):
    s = stream.sensors(stream.split("test")[0])
    est = SequenceEstimate(s.name, device_joints(s.joints, s.headset_pose), s.headset_pose)
    assert np.allclose(est.global_joints(), s.joints, atol=1e-9)
    head = est.joints_headset[:, JOINT_INDEX["Head"]]
    assert np.allclose(head, head[0], atol=1e-6)  # the head rides rigidly under the headset


def test_cli_train_resume_eval_and_report(quest_dir, tmp_path):
    runner = CliRunner()
    run, out = tmp_path / "run", tmp_path / "run" / "test.json"
    args = [
        "train",
        "unrealego",
        "--dataset",
        str(quest_dir),
        "--out",
        str(run),
        "--backbone",
        "small",
        "--heatmap-epochs",
        "1",
        "--pose-epochs",
        "1",
        "--batch",
        "8",
        "--frame-stride",
        "2",
        "--quiet",
    ]
    res = runner.invoke(bench_main, args)
    assert res.exit_code == 0, res.output
    assert "17 joints (none for: Chest, Neck, Head, L_Thorax, L_Shoulder, R_Thorax, R_Shoulder)" in res.output
    assert {"checkpoint.pt", "config.json", "log.jsonl", "curve.png"} <= {p.name for p in run.iterdir()}
    again = runner.invoke(bench_main, args)  # the same command again: resumes, nothing left to do
    assert again.exit_code == 0 and "starting at step 6" in again.output and "done at step 6" in again.output
    assert load_checkpoint(run, "unrealego").samples == 48

    res = runner.invoke(
        bench_main,
        [
            "eval",
            "unrealego",
            "--checkpoint",
            str(run),
            "--dataset",
            str(quest_dir),
            "--split",
            "test",
            "--out",
            str(out),
            "--quiet",
        ],
    )
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert (data["format"], data["version"], data["method"]) == ("simxr-eval", 1, "unrealego")
    assert data["model"]["physics"] is False and data["source"]["split"] == "test"
    rows = {(r["label"], r["scoring"], r["joints"]): r for r in data["rows"]}
    assert set(rows) == {("all", "until fall", 11), ("all", "until fall", 24)}
    row = rows["all", "until fall", 11]
    assert row["succ"] is None and row["g_mpjpe"] is None and row["frames"] == 23
    assert all(np.isfinite(row[k]) and row[k] > 0 for k in ("mpjpe", "pa_mpjpe", "acc", "vel"))
    assert list(data["per_joint_pa_mpjpe"]) == list(EVAL_JOINT_NAMES) and len(data["in_frame"]) == 11
    table2 = next(t for t in build_tables(load_results([out])) if t.key == "table2")
    (measured,) = table2.rows
    cell = dict(zip(table2.columns, measured))
    assert cell["method"] == "unrealego" and cell["physics"] == "no"
    assert cell["Succ (%)"] is None and cell["G-MPJPE"] is None and cell["MPJPE"].value == pytest.approx(row["mpjpe"])
    assert cell["conditions"].startswith("supervised on the training frames")
    assert cell["teacher mixture"] == cell["replay"] == "-" and cell["residual bound"] == "-"


def test_bad_input_is_one_line(quest_dir, stream, network, frames, tmp_path):
    runner = CliRunner()
    res = runner.invoke(
        bench_main,
        ["train", "unrealego", "--dataset", str(tmp_path / "nothing"), "--out", str(tmp_path / "run"), "--quiet"],
    )
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert res.output.strip().count("\n") == 0 and "not a rendered dataset" in res.output
    other = tmp_path / "simxr_run"
    save_checkpoint(other, TrainingCheckpoint(method="simxr", config={}, model={}))
    res = runner.invoke(bench_main, ["eval", "unrealego", "--checkpoint", str(other), "--dataset", str(quest_dir)])
    assert res.exit_code == 2 and "holds a 'simxr' model, not 'unrealego'" in res.output
    assert res.output.strip().count("\n") == 0
    with pytest.raises(InputError, match="expects 4 images of 160x100"):
        check_fits(UnrealEgoConfig(image_size=(100, 160)), stream, "ckpt")
    _trainer(stream, network, frames, tmp_path / "run2").train(max_steps=1)
    with pytest.raises(InputError, match="other settings"):
        _trainer(stream, network, frames, tmp_path / "run2", UnrealEgoTrainConfig(batch=4, frame_stride=2))
    with pytest.raises(InputError, match="holds a 'unrealego' model"):
        load_checkpoint(tmp_path / "run2", "simxr")
