"""The method contract: a method defined only here (config, model, policy, spec) registers,
trains and evaluates through the generic ``train METHOD`` / ``eval METHOD`` commands, with
no edit anywhere else in the package."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from torch import nn

from simxr_bench.checkpoint import load_checkpoint
from simxr_bench.cli import main
from simxr_bench.layers import RunningNorm
from simxr_bench.policies.action_space import action_dim
from simxr_bench.policies.config_io import DictConfig
from simxr_bench.policies.options import option
from simxr_bench.policies.registry import MethodSpec, load_policy, method_of, methods, register, unregister
from simxr_bench.policies.simxr.policy import SimXRPolicy
from simxr_bench.sim.features import PROPRIO_DIM


@dataclass(frozen=True)
class ToyConfig(DictConfig):
    """A blind linear student: proprioception and the headset feature -> PD-target offsets."""

    tuple_fields: ClassVar[tuple[str, ...]] = ("image_size",)

    width: int = 16
    views: int = 4
    image_size: tuple[int, int] = (120, 160)
    vision: bool = False
    headset: bool = True
    headset_feature: str = "code24"
    residual: bool = False
    residual_bound: float = 0.0
    gru: bool = False


class ToyNet(nn.Module):
    encoder = None  # no backbone: the trainer's latents are empty
    frozen = False

    def __init__(self, config: ToyConfig):
        super().__init__()
        self.config = config
        self.proprio_norm = RunningNorm(PROPRIO_DIM)
        self.net = nn.Sequential(
            nn.Linear(PROPRIO_DIM + 24, config.width), nn.Tanh(), nn.Linear(config.width, action_dim(config.residual))
        )

    def image_latent(self, images, batch: int) -> torch.Tensor:
        return torch.zeros(batch, 0, device=self.proprio_norm.mean.device)

    def update_normalizers(self, proprio: torch.Tensor, headset: torch.Tensor | None) -> None:
        self.proprio_norm.update(proprio)

    def forward(self, proprio, headset, images=None, hidden=None, latent=None):
        return self.net(torch.cat([self.proprio_norm(proprio), headset], dim=-1)), None


class ToyPolicy(SimXRPolicy):
    name = "toy"


@dataclass(frozen=True)
class ToyOptions:
    width: int = option(16, kind="int", low=1)
    """Hidden units of the toy's one layer."""


def _network(shared, own: ToyOptions, views, image_size, vision) -> ToyConfig:
    return ToyConfig(width=own.width, views=views, image_size=image_size, headset=not shared.no_headset)


TOY = MethodSpec(
    name="toy",
    summary="a test's method",
    config=ToyConfig,
    build_model=ToyNet,
    build_policy=ToyPolicy,
    train_options=ToyOptions,
    train_help="Train the toy.\n\n\b\nExample:\n  simxr-bench train toy --dataset D --out R --width 8\n",
    eval_help="Evaluate the toy.",
    hooks={
        "network_config": _network,
        "trainer": lambda own: "simxr_bench.train.distill:DistillTrainer",
        "describe": lambda trainer, shared, own, vision: f"toy of width {own.width}",
    },
)


@pytest.fixture
def toy():
    register(TOY)
    yield TOY
    unregister(TOY.name)


def test_a_method_defined_in_a_test_trains_and_evaluates_through_the_generic_commands(toy, quest_dir, tmp_path):
    assert method_of(ToyConfig()) is toy and "toy" in methods()
    runner = CliRunner()
    listing = runner.invoke(main, ["train", "--help"])
    assert listing.exit_code == 0 and "toy" in listing.output
    helped = runner.invoke(main, ["train", "toy", "--help"])
    assert helped.exit_code == 0, helped.output
    assert "--width" in helped.output and "Hidden units of the toy's one layer." in helped.output  # its docstring
    assert "--teacher" in helped.output and "Privileged imitator" in helped.output  # the trainer's shared options
    assert "simxr-bench train toy --dataset D --out R --width 8" in helped.output  # \b keeps the example's line

    run, out = tmp_path / "run", tmp_path / "toy.json"
    train = ["train", "toy", "--dataset", str(quest_dir), "--out", str(run), "--width", "8", "--epochs", "1"]
    train += ["--envs", "2", "--horizon", "4", "--minibatch", "8", "--mini-epochs", "1", "--eval-every", "0"]
    res = runner.invoke(main, [*train, "--workers", "0", "--quiet"])
    assert res.exit_code == 0, res.output
    assert "toy of width 8" in res.output and f"{run}: epoch 1, 8 samples" in res.output
    ckpt = load_checkpoint(run)
    assert (ckpt.method, ckpt.epoch, ckpt.config["width"]) == ("toy", 1, 8)
    policy, _ = load_policy(run)
    assert isinstance(policy, ToyPolicy) and policy.model.net[0].out_features == 8

    args = ["eval", "toy", "--checkpoint", str(run), "--dataset", str(quest_dir), "--workers", "0", "--envs", "2"]
    res = runner.invoke(main, [*args, "--out", str(out), "--quiet"])
    assert res.exit_code == 0, res.output
    table = json.loads(out.read_text())
    assert (table["format"], table["method"], table["model"]["config"]["width"]) == ("simxr-eval", "toy", 8)
    row = next(r for r in table["rows"] if (r["label"], r["scoring"], r["joints"]) == ("all", "PHC", 11))
    assert row["sequences"] >= 1 and np.isfinite(row["mpjpe"])
    assert f"wrote {out}" in res.output


def test_an_unregistered_method_is_no_command(quest_dir):
    res = CliRunner().invoke(main, ["train", "toy", "--dataset", str(quest_dir)])
    assert res.exit_code == 2 and "No such command 'toy'" in res.output
