"""Rendering on Ray (simxr_data.ray_pool): a local Ray instance renders the same bytes as
local processes; a job's error and a lost worker end the run as locally; an unreachable
cluster is one line, exit 2, nothing written."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from simxr_data.cli import main
from simxr_data.errors import InputError
from simxr_data.pool import WorkerDied
from tests.jobs import SLOW_RENDER_ARGS, die_on_two, fail_on_two

pytest.importorskip("ray")

TINY = [
    "--sequences",
    "2",
    "--frames-per-sequence",
    "3",
    "--sequences-per-shard",
    "1",
    "--render-size",
    "160x120",
    "--workers",
    "2",
    "--quiet",
]


def _report_twice(job: int) -> int:
    from simxr_data.pool import report_progress

    report_progress(1)
    report_progress(1)
    return -job


@pytest.fixture(scope="module")
def ray_local():
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_jobs_errors_and_lost_workers_on_ray(ray_local):
    from simxr_data.ray_pool import run_jobs_on_ray

    seen = []
    assert dict(run_jobs_on_ray(_report_twice, [1, 2, 3], 2, on_progress=seen.append)) == {1: -1, 2: -2, 3: -3}
    assert seen == [1] * 6
    with pytest.raises(InputError, match="bad job"):
        list(run_jobs_on_ray(fail_on_two, [1, 2, 3], 2))
    with pytest.raises(WorkerDied, match=r"worker \d died \(lost: its process or node died\) while doing job 2"):
        list(run_jobs_on_ray(die_on_two, [1, 2, 3], 2, describe=lambda j: f"doing job {j}"))


def test_a_render_on_ray_has_the_bytes_of_a_local_render(tmp_path, ray_local):
    local, on_ray, collected = tmp_path / "local", tmp_path / "ray", tmp_path / "collected"
    for out, extra in ((local, []), (on_ray, ["--ray"]), (collected, ["--ray", "--collect"])):
        result = CliRunner().invoke(main, ["render", "--out", str(out), *TINY, *extra])
        assert result.exit_code == 0, result.output
    for name in ("shard-00000.mcap", "shard-00001.mcap", "index.parquet"):
        assert (local / name).read_bytes() == (on_ray / name).read_bytes() == (collected / name).read_bytes(), name
    result = CliRunner().invoke(main, ["render", "--out", str(tmp_path / "x"), *TINY, "--collect"])
    assert result.exit_code == 2 and "give --ray too" in result.stderr and not (tmp_path / "x").exists()


def test_an_unreachable_cluster_is_one_line(tmp_path):
    out = tmp_path / "ds"
    result = CliRunner().invoke(main, ["render", "--out", str(out), *TINY, "--ray", "127.0.0.1:1"])
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2 and lines == ["error: cannot reach a Ray cluster at '127.0.0.1:1': Connection refused"]
    assert not out.exists()


def test_batched_environments_and_the_imitation_table_on_ray_match_local(ray_local):
    import numpy as np

    from simxr_bench.eval.imitation import ImitatorSpec, evaluate_imitator
    from simxr_bench.sim.batched import BatchedEnv
    from simxr_data.builtin.generator import generate_clip

    clip = generate_clip("walk", seed=2, duration=1.0)
    states = []
    for ray in (None, "local"):
        with BatchedEnv(2, workers=2, rig=None, ray=ray) as env:
            env.set_clips({"walk": clip})
            step = env.reset([0, 1], ["walk", "walk"], [4, 0])
            for _ in range(3):
                step = env.step(step.state.qpos[:, 7:])
            states.append(step.state.body_pos)
    assert np.array_equal(states[0], states[1])
    clips = [("walk", clip)]
    tables = [
        evaluate_imitator(clips, ImitatorSpec("tracking", 0.1), 2, progress=False, ray=r) for r in (None, "local")
    ]
    assert tables[0].rows[0].g_mpjpe == tables[1].rows[0].g_mpjpe


def _ray_render_workers() -> list:
    import psutil

    found = []
    for p in psutil.process_iter(["cmdline"]):
        cmd = " ".join(p.info["cmdline"] or [])
        if cmd.startswith("ray::JobWorker"):
            found.append(p)
    return found


def test_a_ray_worker_killed_mid_shard_then_resume(tmp_path):
    """A render started with --ray; its Ray actor writing a shard killed: one line, exit 1, no
    temporary or complete-looking shard left; the same command then finishes a valid dataset."""
    import subprocess
    import sys
    import time

    from mcap.reader import make_reader

    from simxr_data.shards.verify import verify_dataset

    out = tmp_path / "ds"
    args = ["render", "--out", str(out), *SLOW_RENDER_ARGS, "--ray"]
    cmd = [sys.executable, "-c", "from simxr_data.cli import main; main()", *args]
    proc = subprocess.Popen(cmd, start_new_session=True, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while not list(out.glob(".shard-*.tmp")) and time.time() < deadline:
        time.sleep(0.05)
    assert list(out.glob(".shard-*.tmp")), "no shard was started within 240 s"
    writing = [w for w in _ray_render_workers() if any(f.path.endswith(".tmp") for f in w.open_files())]
    writing[0].kill()
    _, err = proc.communicate(timeout=120)
    lines = err.strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1, err
    assert "died (lost: its process or node died) while rendering shard-0000" in lines[0]
    assert not list(out.glob(".*.tmp"))  # the killed actor's temporary shard is removed
    for shard in out.glob("shard-*.mcap"):  # what is left is whole: every chunk's CRC holds
        with open(shard, "rb") as f:
            assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) > 0
    rerun = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert verify_dataset(out).ok
