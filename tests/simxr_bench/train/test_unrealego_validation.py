"""UnrealEgo trains until its validation loss stops falling, on a validation part of the training split."""

from __future__ import annotations

import pytest

from simxr_bench.policies.unrealego.config import UnrealEgoConfig
from simxr_bench.sensors import SensorStream
from simxr_bench.train.unrealego import UnrealEgoTrainConfig, UnrealEgoTrainer, validation_sequences


@pytest.fixture(scope="module")
def stream(quest_dir) -> SensorStream:
    return SensorStream(quest_dir)


def test_validation_is_held_out_of_the_training_split_and_stops_a_stalled_stage(tmp_path, stream):
    cfg = UnrealEgoTrainConfig(
        heatmap_epochs=10, pose_epochs=10, batch=8, frame_stride=2, lr=0.0, patience=1, checkpoint_every=50
    )
    train = stream.split("train")
    held = validation_sequences(train, cfg)
    assert held and set(held) < set(train) and not set(held) & set(stream.split("test"))
    network = UnrealEgoConfig(backbone="small", decoder=(32, 32, 16, 16))
    trainer = UnrealEgoTrainer(stream, network, cfg, tmp_path / "run")
    assert set(trainer.frames.names) == set(train) - set(held)
    assert set(trainer.val_frames.names) == set(held)
    trainer.train()
    # lr 0: only batch norm's running statistics move, and the validation loss does not fall
    # after a stage's first epoch, so each stage ends after patience + 1 = 2 of its 10 epochs
    stages = [h["stage"] for h in trainer.history]
    assert stages == ["heatmap", "heatmap", "pose", "pose"] and trainer.done()
    assert all("val_loss" in h and h["seconds"] > 0 for h in trainer.history)
    assert trainer.history[1]["val_loss"] >= trainer.history[0]["val_loss"]
    # a resumed run is done too (the stall is in the checkpoint)
    again = UnrealEgoTrainer(stream, network, cfg, tmp_path / "run")
    assert again.done() and again.stalled_epochs == 1


def test_no_patience_means_no_validation(stream):
    cfg = UnrealEgoTrainConfig(heatmap_epochs=1, pose_epochs=1, batch=8)
    assert cfg.patience == 0
    with pytest.raises(ValueError, match="validation"):
        UnrealEgoTrainConfig(validation=1.5)
