"""Robust runs (issue 15): one writer per folder, failed starts leave nothing, resume keeps only
intact shards, dead workers stop the run, a dead parent takes its workers, Ctrl-C is one line."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from simxr_data.cli import main
from simxr_data.errors import InputError
from simxr_data.locking import LOCK_NAME, folder_lock
from simxr_data.render import RenderConfig, render_dataset
from simxr_data.shards.verify import verify_dataset
from simxr_data.shards.writer import sha256_file
from tests.jobs import SLOW_RENDER_ARGS, die_on_two, fail_on_two
from tests.signal_checks import children, wait_for

TINY = {
    "sequences": 2,
    "frames_per_sequence": 6,
    "sequences_per_shard": 1,
    "render_size": (160, 120),
    "progress": False,
}
# long enough shards (2 x 40 frames) to kill a worker in the middle of one
SLOW_CLI = SLOW_RENDER_ARGS
# Ctrl-C reaches the command and raises KeyboardInterrupt there, as in a terminal's command, even
# where this test process has SIGINT ignored or blocked (children inherit both)
PY = [
    sys.executable,
    "-c",
    (
        "import signal; signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT]); "
        "signal.signal(signal.SIGINT, signal.default_int_handler); from simxr_data.cli import main; main()"
    ),
]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("robust") / "ds"
    render_dataset(RenderConfig(out=out, **TINY))
    return out


def _hashes(folder: Path) -> dict[str, str]:
    return {p.name: sha256_file(p) for p in sorted(folder.glob("shard-*.mcap"))}


def _hold_lock(folder: Path) -> subprocess.Popen:
    """Another process holding the folder's lock (as a running render would)."""
    code = (
        "import sys, time; from simxr_data.locking import folder_lock\n"
        "with folder_lock(sys.argv[1], 'simxr-data render'):\n"
        "    print('locked', flush=True); time.sleep(120)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code, str(folder)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


# ------------------------------------------------------------------ item 2: one writer
def test_a_second_writer_is_refused_naming_the_holder(tmp_path):
    out = tmp_path / "ds"
    holder = _hold_lock(out)
    try:
        t0 = time.perf_counter()
        with pytest.raises(InputError) as err:
            render_dataset(RenderConfig(out=out, **TINY))
        assert time.perf_counter() - t0 < 5  # at once, before anything is rendered
        assert f"pid {holder.pid}" in str(err.value) and "\n" not in str(err.value)
        result = CliRunner().invoke(main, ["import", "--out", str(out), "--quiet"])
        assert result.exit_code == 2 and f"pid {holder.pid}" in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
        assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME]  # nothing written by either
    finally:
        holder.kill()
        holder.wait()
    with folder_lock(out, "test"):  # released when the holder died (kill -9)
        pass
    render_dataset(RenderConfig(out=out, **TINY))
    assert not (out / LOCK_NAME).exists()  # removed on release
    assert verify_dataset(out).ok


def test_adt_shards_are_locked_too(tmp_path):
    from tests.simxr_data.adt.test_adt_shards import ADT_SAMPLE

    if not ADT_SAMPLE.is_dir():
        pytest.skip("../shared/data/adt_sample not present")
    out = tmp_path / "adt"
    holder = _hold_lock(out)
    try:
        result = CliRunner().invoke(main, ["adt-shards", str(ADT_SAMPLE), "--out", str(out)])
        assert result.exit_code == 2 and f"pid {holder.pid}" in result.stderr
    finally:
        holder.kill()
        holder.wait()


# ------------------------------------------------------------------ item 3: failed starts
def test_a_failed_start_leaves_nothing_and_the_fixed_command_runs(tmp_path):
    photos = tmp_path / "photos"
    photos.mkdir()
    (photos / "a.jpg").write_bytes(b"not a jpeg")
    out = tmp_path / "ds"
    with pytest.raises(InputError, match="a.jpg"):
        render_dataset(RenderConfig(out=out, backgrounds=photos, **TINY))
    assert not out.exists()
    garbage = tmp_path / "SMPL_NEUTRAL.pkl"
    garbage.write_bytes(b"garbage")
    with pytest.raises(InputError):
        render_dataset(RenderConfig(out=out, body="smpl", body_model=garbage, **TINY))
    assert not out.exists()

    from simxr_data.importers.import_motions import BuiltinSpec, import_motions

    lib = tmp_path / "lib"
    import_motions("builtin", lib, builtin=BuiltinSpec(("wave",), 1, 0, 2.0), progress=False)
    clip = next((lib / "clips").glob("*.npz"))
    saved = clip.read_bytes()
    clip.write_bytes(saved[:100])  # corrupt
    with pytest.raises(InputError, match="does not match the library index"):
        render_dataset(RenderConfig(out=out, motions=str(lib), **TINY))
    clip.unlink()
    with pytest.raises(InputError, match="missing"):
        render_dataset(RenderConfig(out=out, motions=str(lib), **TINY))
    assert not out.exists()
    clip.write_bytes(saved)  # fixed: the same command is not refused as "other arguments"
    assert render_dataset(RenderConfig(out=out, motions=str(lib), **TINY)).shards_written == 1


def test_a_no_op_rerun_rewrites_nothing(tiny):
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in tiny.iterdir()}
    report = render_dataset(RenderConfig(out=tiny, **TINY))
    assert report.shards_kept == 2 and report.shards_written == 0
    assert {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in tiny.iterdir()} == before


# ------------------------------------------------------------------ item 4: checked resume
def _flip(path: Path, where: float) -> None:
    data = bytearray(path.read_bytes())
    data[int(len(data) * where)] ^= 0x10
    path.write_bytes(bytes(data))


def test_resume_redoes_a_damaged_shard(tiny, tmp_path):
    out = tmp_path / "damaged"
    shutil.copytree(tiny, out)
    _flip(out / "shard-00001.mcap", 0.5)
    report = render_dataset(RenderConfig(out=out, **TINY))
    assert report.shards_kept == 1 and report.shards_written == 1
    assert _hashes(out) == _hashes(tiny) and verify_dataset(out).ok
    # a killed first run wrote no index: the kept shard's CRCs decide
    (out / "index.parquet").unlink()
    meta = json.loads((out / "dataset.json").read_text())
    (out / "dataset.json").write_text(json.dumps({**meta, "complete": False}))
    _flip(out / "shard-00000.mcap", 0.3)
    report = render_dataset(RenderConfig(out=out, **TINY))
    assert report.shards_kept == 1 and report.shards_written == 1
    assert _hashes(out) == _hashes(tiny) and verify_dataset(out).ok


# ------------------------------------------------------------------ item 1: worker lifecycle
def _workers(pid: int) -> list:
    """The render's worker processes (spawned; not the resource tracker)."""
    import psutil

    out = []
    for c in children(pid):
        try:
            if "spawn_main" in " ".join(c.cmdline()):
                out.append(c)
        except psutil.NoSuchProcess:
            pass
    return out


def _start(out: Path, extra: list[str] = ()) -> subprocess.Popen:
    return subprocess.Popen(
        PY + ["render", "--out", str(out), *SLOW_CLI, *extra],
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(proc: subprocess.Popen, timeout: float) -> tuple[int, str, float]:
    t0 = time.perf_counter()
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"the command did not end within {timeout} s (hang)")
    return proc.returncode, err, time.perf_counter() - t0


def test_a_worker_killed_at_start_up_ends_the_run_in_seconds(tmp_path):
    out = tmp_path / "ds"
    proc = _start(out)
    wait_for(lambda: _workers(proc.pid), what="a worker")
    _workers(proc.pid)[0].kill()  # right after it appears: while it starts and receives its set-up
    rc, err, seconds = _finish(proc, 30)
    lines = err.strip().splitlines()
    assert rc == 1 and len(lines) == 1, err
    assert lines[0].startswith("error: worker ") and "died (signal 9) while" in lines[0]
    assert "re-run the same command to resume" in lines[0]
    assert seconds < 10


def test_a_worker_killed_mid_shard_then_resume(tmp_path):
    out = tmp_path / "ds"
    proc = _start(out)
    wait_for(lambda: list(out.glob(".shard-*.tmp")), what="a shard being written")
    # two concurrent renders: the second is refused at once (in this process: no start-up to wait for)
    other = CliRunner().invoke(main, ["render", "--out", str(out), *SLOW_CLI])
    assert other.exit_code == 2 and f"pid {proc.pid}" in other.stderr
    assert len(other.stderr.strip().splitlines()) == 1
    writing = [w for w in _workers(proc.pid) if any(f.path.endswith(".tmp") for f in w.open_files())]
    writing[0].kill()  # the worker writing a shard
    rc, err, seconds = _finish(proc, 30)
    assert rc == 1 and len(err.strip().splitlines()) == 1, err
    assert "while rendering shard-0000" in err and seconds < 10
    assert not list(out.glob(".*.tmp"))  # the dead worker's temporary shard is removed
    cfg = RenderConfig(
        out=out, sequences=2, frames_per_sequence=40, sequences_per_shard=1, render_size=(160, 120), progress=False
    )
    render_dataset(cfg)
    assert verify_dataset(out).ok


def test_the_parent_killed_takes_its_workers_with_it(tmp_path):
    out = tmp_path / "ds"
    proc = _start(out)
    wait_for(lambda: list(out.glob(".shard-*.tmp")), what="a shard being written")
    started = children(proc.pid)
    assert len(started) >= 2
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    t0 = time.perf_counter()
    psutil = pytest.importorskip("psutil")
    _, alive = psutil.wait_procs(started, timeout=10)
    assert not alive, [c.cmdline() for c in alive]
    assert time.perf_counter() - t0 < 10


def test_ctrl_c_is_one_line_exit_130_and_removes_temporaries(tmp_path):
    out = tmp_path / "ds"
    proc = _start(out)
    wait_for(lambda: list(out.glob(".shard-*.tmp")), what="a shard being written")
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    rc, err, seconds = _finish(proc, 30)
    assert rc == 130 and err.strip().splitlines() == ["error: interrupted; re-run the same command to resume"], err
    assert not list(out.glob(".*.tmp")) and seconds < 10


def test_pool_reports_worker_errors_and_deaths():
    from simxr_data.pool import WorkerDied, run_jobs

    results = dict(run_jobs(abs, [-1, -2, -3], 2))
    assert results == {-1: 1, -2: 2, -3: 3}
    with pytest.raises(InputError, match="bad job"):
        list(run_jobs(fail_on_two, [1, 2, 3], 2))
    t0 = time.perf_counter()
    with pytest.raises(WorkerDied, match=r"worker \d died \(signal 9\) while doing job 2"):
        list(run_jobs(die_on_two, [1, 2, 3], 2, describe=lambda j: f"doing job {j}"))
    assert time.perf_counter() - t0 < 30


def test_threads_are_capped_in_workers():
    from simxr_data.pool import run_jobs

    for _, env in run_jobs(_thread_env, [0, 1], 2):
        assert env["OMP_NUM_THREADS"] == "1" and env["OPENBLAS_NUM_THREADS"] == "1" and env["torch"] == 1


def _thread_env(_: int) -> dict:
    import torch

    return {
        "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
        "torch": torch.get_num_threads(),
    }


class _Counter:
    """A stateful worker object for the Actors test."""

    def __init__(self, start: int):
        self.value = start

    def add(self, k: int) -> int:
        self.value += k
        return self.value

    def fail(self) -> None:
        raise InputError(None, "bad call")

    def die(self) -> None:
        os.kill(os.getpid(), signal.SIGKILL)


def test_actors_keep_state_and_a_dead_one_ends_the_call_at_once():
    from simxr_data.pool import Actors, WorkerDied

    with Actors(_Counter, [(0,), (10,)], name="counter") as actors:
        assert actors.call("add", [(1,), (2,)]) == [1, 12]
        assert actors.call("add", [(1,), (1,)]) == [2, 13]  # each keeps its own state
        with pytest.raises(InputError, match="bad call"):
            actors.call("fail", [(), ()])
        assert actors.call("add", [(0,), (0,)]) == [2, 13]  # an exception leaves the worker running
        pids = [w.process.pid for w in actors._pool]
        t0 = time.perf_counter()
        with pytest.raises(WorkerDied, match=r"worker 1 died \(signal 9\) while running counter.die"):
            actors.call("die", [(), ()])
        assert time.perf_counter() - t0 < 10
    time.sleep(0.5)
    for pid in pids:  # all reaped
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_a_batched_env_worker_killed_is_an_error_not_a_hang():
    from simxr_bench.sim.batched import BatchedEnv
    from simxr_bench.sim.success import NO_TERMINATION
    from simxr_data.pool import WorkerDied

    with BatchedEnv(2, workers=2, rig=None) as env:
        os.kill(env._actors._pool[1].process.pid, signal.SIGKILL)
        t0 = time.perf_counter()
        with pytest.raises(WorkerDied, match="worker 2 died"):
            env.set_termination(NO_TERMINATION)
        assert time.perf_counter() - t0 < 10


# ------------------------------------------------------------------ item 6: CRCs on read
def test_a_flipped_bit_never_reads_back_as_data(tiny, tmp_path):
    """40 single-bit flips over a shard: each read gives the original frames or an InputError
    naming the shard and the sequence (never other data, never another error type)."""
    from simxr_data import Dataset

    original = Dataset(tiny)
    seq = original.sequence_ids[1]
    shard = original.rows[seq]["shard"]
    truth = original.sequence(seq)
    data = (tiny / shard).read_bytes()
    rng = np.random.default_rng(0)
    errors = 0
    for k in range(40):
        out = tmp_path / f"f{k}"
        shutil.copytree(tiny, out)
        flipped = bytearray(data)
        pos = int(rng.integers(len(flipped)))
        flipped[pos] ^= 1 << int(rng.integers(8))
        (out / shard).write_bytes(bytes(flipped))
        try:
            got = Dataset(out).sequence(seq)
        except InputError as err:
            assert shard in str(err) and seq in str(err) and "\n" not in str(err), str(err)
            errors += 1
            continue
        assert all(np.array_equal(got[key], truth[key]) for key in truth), f"flip at byte {pos}: other data"
    assert errors >= 30  # almost every byte of a shard is chunk data or summary, both CRC-checked


# ------------------------------------------------------------------ item 5: verify finds everything
def _copy_with_rows(src: Path, dest: Path, edit) -> Path:
    from simxr_data.shards.index import read_index, write_index

    shutil.copytree(src, dest)
    write_index(dest, edit(read_index(dest)))
    return dest


def test_verify_finds_everything(tiny, tmp_path):
    both = tmp_path / "both"  # one shard holding both sequences
    render_dataset(RenderConfig(out=both, **{**TINY, "sequences_per_shard": 2}))
    assert verify_dataset(both).ok

    def problems(folder: Path) -> list[str]:
        return [f"{shard}: {problem}" for shard, problem in verify_dataset(folder).problems]

    missing = problems(_copy_with_rows(both, tmp_path / "missing", lambda rows: rows[:1]))
    assert any("is in the shard but not in the index" in p for p in missing), missing
    dup = problems(_copy_with_rows(tiny, tmp_path / "dup", lambda rows: rows + rows[:1]))
    assert any("is listed 2 times" in p for p in dup), dup
    gone = _copy_with_rows(tiny, tmp_path / "gone", lambda rows: rows[:1])  # a shard and its row removed
    (gone / "shard-00001.mcap").unlink()
    assert any("dataset.json says 2" in p for p in problems(gone))

    stray = tmp_path / "stray"
    shutil.copytree(tiny, stray)
    (stray / "notes.txt").write_text("mine")
    (stray / "extra").mkdir()
    report = verify_dataset(stray)
    assert report.ok and any("notes.txt: stray file" in w for w in report.warnings)
    assert any("extra: stray folder" in w for w in report.warnings)

    folder = tmp_path / "folder"
    shutil.copytree(tiny, folder)
    (folder / "shard-00000.mcap").unlink()
    (folder / "shard-00000.mcap").mkdir()
    assert problems(folder) == ["shard-00000.mcap: is a folder, not a shard file"]
    result = CliRunner().invoke(main, ["verify", str(folder)])
    assert result.exit_code == 1 and "is a folder" in result.output

    unfinished = tmp_path / "unfinished"
    unfinished.mkdir()
    meta = json.loads((tiny / "dataset.json").read_text())
    (unfinished / "dataset.json").write_text(json.dumps({**meta, "complete": False}))
    assert problems(unfinished) == [
        "dataset.json: the run stopped before its first of 2 shards finished; re-run the command"
    ]


# ------------------------------------------------------------------ item 7: bad inputs, one line each
def _amass(path: Path, case: str) -> None:
    good = {"poses": np.zeros((40, 72)), "trans": np.zeros((40, 3)), "mocap_framerate": 30.0}
    if case == "not_a_zip":
        path.write_bytes(b"hello, not an archive")
    elif case == "truncated":
        np.savez(path, **good)
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    else:
        bad = {
            "object_array": {"poses": np.array([None] * 40, dtype=object)},
            "string_poses": {"poses": np.full((40, 72), "a")},
            "string_rate": {"mocap_framerate": "thirty"},
            "vector_rate": {"mocap_framerate": np.array([30.0, 60.0])},
        }[case]
        np.savez(path, **{**good, **bad})


@pytest.mark.parametrize(
    "case, message",
    [
        ("not_a_zip", "not an npz file"),
        ("truncated", "truncated"),
        ("object_array", "poses is not a numeric array"),
        ("string_poses", "poses must be numbers"),
        ("string_rate", "mocap_framerate must be numbers"),
        ("vector_rate", "mocap_framerate must be one number"),
    ],
)
def test_bad_amass_is_one_line(tmp_path, case, message):
    path = tmp_path / f"{case}.npz"
    _amass(path, case)
    result = CliRunner().invoke(
        main, ["import", "--source", "amass", str(path), "--out", str(tmp_path / "lib"), "--quiet"]
    )
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1 and lines[0].startswith(f"error: {path}: "), result.stderr
    assert message in lines[0] and not (tmp_path / "lib").exists()


@pytest.mark.parametrize("command", ["render --motions DS --out NEW", "import --out DS", "info DS --check"])
def test_a_dataset_given_as_a_motion_library(tiny, tmp_path, command):
    args = [str(tiny) if a == "DS" else str(tmp_path / "new") if a == "NEW" else a for a in command.split()]
    before = {p.name: p.stat().st_mtime_ns for p in tiny.iterdir()}
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2 and "is a rendered dataset" in result.stderr, result.output
    assert len(result.stderr.strip().splitlines()) == 1
    assert {p.name: p.stat().st_mtime_ns for p in tiny.iterdir()} == before and not (tmp_path / "new").exists()


def test_a_dataset_given_to_eval_imitator_as_a_library(tiny, tmp_path):
    from simxr_bench.cli import main as bench

    result = CliRunner().invoke(
        bench, ["eval", "imitator", "--motions", str(tiny), "--out", str(tmp_path / "t.json"), "--quiet"]
    )
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1 and "is a rendered dataset" in lines[0], result.output
    assert not (tmp_path / "t.json").exists()


def test_absurd_bvh_values_are_reported(tmp_path, cmu_dir):
    lines = (cmu_dir / "02_01.bvh").read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("MOTION")) + 3
    lines[start:] = [" ".join(["1e300"] + line.split()[1:]) for line in lines[start:]]
    path = tmp_path / "absurd.bvh"
    path.write_text("\n".join(lines) + "\n")
    result = CliRunner().invoke(
        main, ["import", "--source", "bvh", str(path), "--out", str(tmp_path / "lib"), "--quiet"]
    )
    assert result.exit_code == 2 and "absurd values" in result.stderr and not (tmp_path / "lib").exists()


def test_an_import_killed_mid_clip_leaves_no_temporary_behind(tmp_path):
    from simxr_data.library import MotionLibrary

    lib = tmp_path / "lib"
    MotionLibrary.open_or_create(lib)  # what an import does before writing its first clip
    (lib / "clips" / ".builtin_wave_0000_000.npz.1234abcd.tmp").write_bytes(b"half a clip")  # as a kill leaves it
    result = CliRunner().invoke(
        main,
        [
            "import",
            "--out",
            str(lib),
            "--activities",
            "wave",
            "--clips-per-activity",
            "1",
            "--duration",
            "2",
            "--quiet",
        ],
    )
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (lib / "clips").iterdir()) == ["builtin_wave_0000_000.npz"]


def test_a_full_disk_is_one_line_saying_how_to_resume(tmp_path):
    import resource

    out = tmp_path / "ds"
    limit = 60 * 1024  # bytes per file: dataset.json fits, a shard does not (as a full disk)
    proc = subprocess.run(
        PY + ["render", "--out", str(out), *SLOW_CLI],
        check=False,
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)),
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0] == (
        f"error: {out}: file too large (file-size limit reached) (wrote 0 of 2 shards; free space and re-run to resume)"
    )
    assert not out.exists()  # nothing was finished: nothing is left


@pytest.fixture
def read_only_folder(tmp_path):
    """An empty read-only file system (a tmpfs mounted ro; needs the right to mount)."""
    where = tmp_path / "ro"
    where.mkdir()
    if (
        subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(where)], check=False, capture_output=True
        ).returncode
        != 0
    ):
        pytest.skip("cannot mount a read-only tmpfs here (needs root and CAP_SYS_ADMIN)")
    yield where
    subprocess.run(["umount", str(where)], check=False)


@pytest.mark.parametrize(
    "command", ["render --sequences 1 --frames-per-sequence 4 --quiet", "import --source builtin --quiet"]
)
def test_a_read_only_disk_is_one_line(read_only_folder, command):
    out = read_only_folder / "out"
    result = CliRunner().invoke(main, [*command.split()[:1], "--out", str(out), *command.split()[1:]])
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2 and lines == [f"error: {out}: cannot create the output folder: read-only file system"]
