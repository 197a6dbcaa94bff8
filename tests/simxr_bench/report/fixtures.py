"""Constructed evaluation files for the report's tests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from simxr_bench.cli import main as bench_main

WRISTS = ("L_Wrist", "R_Wrist")


def eval_file(
    folder: Path,
    method: str,
    config: dict,
    succ: np.ndarray,
    g: np.ndarray,
    seed: int = 0,
    samples: int = 1200,
    config_hash: str = "abc",
    split: str = "test",
    wrists: np.ndarray | None = None,
) -> Path:
    """A constructed simxr-eval file: per sequence a success and G-MPJPE (20 frames each),
    and with ``wrists`` both wrists' PA-MPJPE."""
    names = [f"seq{i:03d}" for i in range(len(succ))]
    errors = {"g_mpjpe": g, "mpjpe": g - 2.0, "pa_mpjpe": g / 2.0, "acc": np.full_like(g, 5.0), "vel": g / 10}
    episodes = [
        {
            "name": n,
            "frames": 21,
            "success": bool(succ[i]),
            "errors": {k: [float(v[i]) * 20, 20] for k, v in errors.items()},
            **({} if wrists is None else {"per_joint_pa": {j: [float(wrists[i]) * 20, 20] for j in WRISTS}}),
        }
        for i, n in enumerate(names)
    ]
    row = {
        "label": "all",
        "scoring": "until fall",
        "joints": 11,
        "sequences": len(names),
        "frames": 20 * len(names),
        "succ": float(np.mean(succ)),
        **{k: float(np.mean(v)) for k, v in errors.items()},
    }
    folder.mkdir(parents=True, exist_ok=True)
    run = folder / f"{method}_{len(list(folder.iterdir()))}_seed{seed}"
    run.mkdir(parents=True)
    data = {
        "format": "simxr-eval",
        "version": 1,
        "method": method,
        "source": {
            "checkpoint": f"{run}/checkpoint.pt",
            "split": split,
            "dataset": {"rig": "quest2", "config_hash": config_hash},
            "samples": samples,
            "budget": samples,
        },
        "model": {
            "config": {"backbone": "small", **config},
            "train_config": {"objective": "dagger", "seed": seed, "num_envs": 8, "horizon": 150, "epochs": 1},
        },
        "rows": [row],
        "per_joint_pa_mpjpe": {},
        "in_frame": [],
        "episodes": episodes,
        "assistance": {"residual_bound": 0.3, "mean": 0.05, "p95": 0.2, "steps": 100},
    }
    (run / "test.json").write_text(json.dumps(data))
    return run / "test.json"


def report_error(args: list[str]) -> str:
    """The one ``error:`` line of a ``simxr-bench`` command that must fail with exit 2."""
    res = CliRunner().invoke(bench_main, args)
    assert res.exit_code == 2, res.output
    (line,) = [x for x in res.output.splitlines() if x.startswith("error:")]
    return line
