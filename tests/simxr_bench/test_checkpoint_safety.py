"""Nothing a user loads can run code (issue 30, items 1 and 3): checkpoints.

A crafted checkpoint (the issue's ``Evil.__reduce__``, which would touch a marker file)
given to every command that reads one is refused in one line, exit 2, and the marker is
never created; a real checkpoint round-trips through the safe form (same actions); an
older checkpoint that needs the unsafe loader is refused with the way to convert it, and
``simxr-bench checkpoint upgrade`` converts it.
"""

from __future__ import annotations

import hashlib
import math
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from simxr_bench.checkpoint import TrainingCheckpoint, load_checkpoint, save_checkpoint
from simxr_bench.cli import main as bench_main
from simxr_bench.policies.registry import load_policy
from simxr_bench.policies.simxr.config import SimXRConfig
from simxr_bench.policies.simxr.model import SimXRNet
from simxr_bench.teachers.registry import shipped_checkpoint
from simxr_bench.teachers.residual.checkpoint import ResidualCheckpoint
from tests.cli_checks import import_builtin


class Evil:
    """The issue's crafted object: unpickling it runs a shell command."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def write_evil(path: Path, marker: Path, method: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": "simxr-checkpoint", "version": 1, "method": method, "config": Evil(marker), "model": {}}
    torch.save(payload, path)
    return path


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> Path:
    return import_builtin(tmp_path_factory.mktemp("lib") / "lib", "walk", 4)


# (name, method the crafted file claims, where it goes, arguments given {evil}, {run}, {lib}, {ds})
COMMANDS = [
    ("eval simxr", "simxr", "file", ["eval", "simxr", "--checkpoint", "{evil}", "--dataset", "{ds}"]),
    ("eval kinpoly-v", "kinpoly_v", "file", ["eval", "kinpoly-v", "--checkpoint", "{evil}", "--dataset", "{ds}"]),
    ("eval unrealego", "unrealego", "file", ["eval", "unrealego", "--checkpoint", "{evil}", "--dataset", "{ds}"]),
    ("eval imitator ppo:", "ppo", "file", ["eval", "imitator", "--motions", "{lib}", "--imitator", "ppo:{evil}"]),
    (
        "eval imitator residual:",
        "residual",
        "file",
        ["eval", "imitator", "--motions", "{lib}", "--imitator", "residual:{evil}"],
    ),
    (
        "eval imitator --checkpoint",
        "residual",
        "file",
        ["eval", "imitator", "--motions", "{lib}", "--imitator", "residual", "--checkpoint", "{evil}"],
    ),
    (
        "train simxr --teacher residual:",
        "residual",
        "file",
        ["train", "simxr", "--dataset", "{ds}", "--out", "{run}", "--teacher", "residual:{evil}"],
    ),
    (
        "train simxr --teacher ppo:",
        "ppo",
        "file",
        ["train", "simxr", "--dataset", "{ds}", "--out", "{run}", "--teacher", "ppo:{evil}"],
    ),
    (
        "train kinpoly-v --teacher residual:",
        "residual",
        "file",
        ["train", "kinpoly-v", "--dataset", "{ds}", "--out", "{run}", "--teacher", "residual:{evil}"],
    ),
    ("resume train simxr", "simxr", "run", ["train", "simxr", "--dataset", "{ds}", "--out", "{run}"]),
    ("resume train kinpoly-v", "kinpoly_v", "run", ["train", "kinpoly-v", "--dataset", "{ds}", "--out", "{run}"]),
    ("resume train unrealego", "unrealego", "run", ["train", "unrealego", "--dataset", "{ds}", "--out", "{run}"]),
    (
        "resume train imitator residual",
        "residual",
        "out",
        ["train", "imitator", "--kind", "residual", "--motions", "{lib}", "--out", "{evil}", "--resume"],
    ),
    (
        "resume train imitator ppo",
        "ppo",
        "out",
        ["train", "imitator", "--kind", "ppo", "--motions", "{lib}", "--out", "{evil}", "--resume"],
    ),
]


@pytest.mark.parametrize(("name", "method", "where", "args"), COMMANDS, ids=[c[0] for c in COMMANDS])
def test_a_crafted_checkpoint_is_refused_by_every_command(tmp_path, quest_dir, library, name, method, where, args):
    marker = tmp_path / "pwned"
    run = tmp_path / "run"
    evil = write_evil(run / "checkpoint.pt" if where == "run" else tmp_path / "evil.pt", marker, method)
    before = hashlib.sha256(evil.read_bytes()).hexdigest()
    filled = [a.format(evil=evil, run=run, lib=library, ds=quest_dir) for a in args]
    result = CliRunner().invoke(bench_main, filled)
    assert result.exit_code == 2, (name, result.output)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, (name, lines)
    assert lines[0].startswith(f"error: {evil}: refused") and "posix.system" in lines[0], (name, lines)
    assert "simxr-bench checkpoint upgrade" in lines[0]
    assert not marker.exists(), name  # the crafted code never ran
    assert hashlib.sha256(evil.read_bytes()).hexdigest() == before  # and the file is left as it was
    if where == "run":
        assert sorted(p.name for p in run.iterdir()) == ["checkpoint.pt"]  # nothing else written
    elif where == "file":
        assert not run.exists() or not (run / "checkpoint.pt").exists()


def _same(a, b) -> bool:
    """Equal contents: tensors element for element, containers item for item (NaN equals NaN)."""
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    both_nan = isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    return a == b or both_nan


def _safe_load(path: Path):
    return torch.load(path, map_location="cpu", weights_only=True)


def test_a_student_checkpoint_round_trips_with_the_same_actions(tmp_path):
    """A SimXR student with numpy replay data, sampler counts, torch's RNG state and numpy numbers
    in its history: the file loads with torch's safe loader, and the rebuilt policy acts the same."""
    torch.manual_seed(0)
    config = SimXRConfig(backbone="small", mlp=(32, 32), views=2, image_size=(24, 32))
    net = SimXRNet(config).eval()
    rng = np.random.default_rng(0)
    replay = {"proprio": rng.normal(size=(5, 358)).astype(np.float32), "images": rng.integers(0, 255, (5, 2, 24, 32))}
    replay["images"] = replay["images"].astype(np.uint8)
    ckpt = TrainingCheckpoint(
        method="simxr",
        config=config.to_dict(),
        model=net.state_dict(),
        rng=torch.get_rng_state(),
        sampler={"sequences": ["a", "b"], "failures": [0, 2], "hard_negatives": True},
        replay={"capacity": 5, "size": 5, "cursor": 0, "data": replay},
        history=[{"epoch": 1, "loss": np.float64(0.25), "samples": np.int64(18)}],
        epoch=1,
    )
    path = save_checkpoint(tmp_path / "run", ckpt)
    raw = _safe_load(path)  # plain torch, weights_only=True
    assert raw["replay"]["data"]["images"].dtype == torch.uint8 and raw["history"][0]["samples"] == 18
    assert type(raw["history"][0]["loss"]) is float
    back = load_checkpoint(path, "simxr")
    for key, value in replay.items():
        assert np.array_equal(np.asarray(back.replay["data"][key]), value)
        assert np.asarray(back.replay["data"][key]).dtype == value.dtype
    assert torch.equal(back.rng, ckpt.rng) and back.sampler == ckpt.sampler
    policy, _ = load_policy(path, "simxr")
    proprio, headset = torch.randn(3, 358), torch.randn(3, config.headset_dim)
    images = torch.randint(0, 255, (3, 2, 24, 32), dtype=torch.uint8)
    with torch.no_grad():
        assert torch.equal(policy.model(proprio, headset, images)[0], net(proprio, headset, images)[0])
    again = save_checkpoint(tmp_path / "again.pt", ckpt)
    assert again.read_bytes() == path.read_bytes()  # the same checkpoint, the same bytes (any file name)


def test_the_shipped_checkpoint_is_in_the_safe_form_and_round_trips(tmp_path):
    path = Path(shipped_checkpoint("residual"))
    raw = _safe_load(path)
    assert raw["format"] == "simxr-checkpoint" and raw["method"] == "residual"
    shipped = ResidualCheckpoint.load(path)
    copy = ResidualCheckpoint.load(shipped.save(tmp_path / "copy.pt"))
    again = _safe_load(tmp_path / "copy.pt")
    assert again.pop("sampler") == {**raw.pop("sampler"), "failures": {}}  # (the shipped run kept no hard negatives)
    assert _same(again, raw)
    assert zipfile.ZipFile(path).namelist()[0] == "archive/data.pkl"  # re-saved by this code (safe form)
    obs = np.random.default_rng(0).normal(size=(4, shipped.model.config.obs_dim)).astype(np.float32)
    for a, b in zip(copy.model.act(obs, deterministic=True), shipped.model.act(obs, deterministic=True)):
        assert np.array_equal(a, b)


def test_an_older_checkpoint_is_refused_then_upgraded_knowingly(tmp_path):
    """A checkpoint as the toolkit wrote them before (numpy arrays in the replay, numpy numbers in
    the history): one line naming the command that converts it; the command converts it."""
    old = tmp_path / "old" / "checkpoint.pt"
    old.parent.mkdir()
    data = {"proprio": np.arange(6, dtype=np.float32).reshape(2, 3)}
    payload = {
        "format": "simxr-checkpoint",
        "version": 1,
        "method": "simxr",
        "config": {},
        "model": {},
        "replay": {"capacity": 0, "size": 2, "cursor": 0, "data": data},
        "history": [{"loss": np.float32(0.5)}],
    }
    torch.save(payload, old)
    result = CliRunner().invoke(bench_main, ["eval", "simxr", "--checkpoint", str(old.parent), "--dataset", "x"])
    assert result.exit_code == 2
    line = result.stderr.strip()
    assert "\n" not in line and line.startswith(f"error: {old}: refused") and "numpy" in line, line
    assert f"simxr-bench checkpoint upgrade {old} NEW.pt" in line
    new = tmp_path / "new"
    result = CliRunner().invoke(bench_main, ["checkpoint", "upgrade", str(old.parent), str(new)])
    assert result.exit_code == 0, result.output
    assert (
        result.stdout.strip() == f"{old.parent} -> {new / 'checkpoint.pt'}: simxr checkpoint in the safe form (epoch 0)"
    )
    back = load_checkpoint(new, "simxr")
    assert np.array_equal(np.asarray(back.replay["data"]["proprio"]), data["proprio"])
    assert back.history == [{"loss": 0.5}]
    same = CliRunner().invoke(bench_main, ["checkpoint", "upgrade", str(new), str(new / "checkpoint.pt")])
    assert same.exit_code == 2 and "another file" in same.stderr


def test_saving_refuses_what_the_safe_loader_could_not_read(tmp_path):
    class Config:  # not a plain value
        pass

    with pytest.raises(TypeError, match=r"checkpoint\['config'\]\['x'\]: a .*Config cannot be stored"):
        save_checkpoint(tmp_path / "run", TrainingCheckpoint(method="simxr", config={"x": Config()}, model={}))
    assert not (tmp_path / "run" / "checkpoint.pt").exists()
