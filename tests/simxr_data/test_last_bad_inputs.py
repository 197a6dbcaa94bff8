"""The last unclean cases of issue 30, item 4: a size-limited disk under ``import``, a killed
import's index temporary, SIGTERM to every long-running ``simxr-data`` command, ``verify``
on a stopped run and on a dataset without its index, ``--output-size`` above the render size."""

from __future__ import annotations

import json
import resource
import shutil
import subprocess
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

from simxr_data.cli import main
from simxr_data.library import INDEX_NAME, MotionLibrary
from simxr_data.render import RenderConfig, render_dataset
from tests.conftest import CMU_DIR, SHARED
from tests.jobs import SLOW_RENDER_ARGS
from tests.signal_checks import DATA, children, temporaries, terminate_when

ADT_SAMPLE = SHARED / "data" / "adt_sample"
ADT_FILES = ("metadata.json", "aria_trajectory.csv", "skeleton_aria_association.json", "Skeleton_T.json")
BVH = CMU_DIR / "02_01.bvh"
needs_bvh = pytest.mark.skipif(not BVH.is_file(), reason="../shared/data/mocap/cmu is not present")
needs_adt = pytest.mark.skipif(not ADT_SAMPLE.is_dir(), reason="../shared/data/adt_sample not present")


def _limited(kib: int):
    """preexec_fn: the shell's ``ulimit -f`` (a file-size limit), in KiB."""
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (kib * 1024, kib * 1024))


def _import(args: list[str], limit_kib: int | None = None) -> subprocess.CompletedProcess:
    pre = _limited(limit_kib) if limit_kib else None
    return subprocess.run(
        [*DATA, "import", *args], check=False, capture_output=True, text=True, preexec_fn=pre, timeout=300
    )


# ------------------------------------------------------------------ import onto a size-limited disk
@needs_bvh
def test_import_onto_a_size_limited_disk_is_one_line_and_leaves_nothing(tmp_path):
    lib = tmp_path / "lib"
    result = _import(["--source", "bvh", str(BVH), "--out", str(lib), "--quiet"], limit_kib=20)
    assert result.returncode == 2, result.stderr
    expected = (
        f"{lib}: file too large (file-size limit reached) (nothing was written; free space and re-run the import)"
    )
    assert result.stderr.strip().splitlines() == [f"error: {expected}"]
    assert not lib.exists()  # no temporary clip, no empty index, no folder


@needs_bvh
def test_import_into_a_library_on_a_size_limited_disk_keeps_its_index(tmp_path):
    lib = tmp_path / "lib"
    assert _import(["--out", str(lib), "--activities", "walk", "--clips-per-activity", "1", "--quiet"]).returncode == 0
    before = (lib / INDEX_NAME).read_bytes()
    result = _import(["--source", "bvh", str(BVH), "--out", str(lib), "--quiet"], limit_kib=20)
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "file too large" in result.stderr and "the library index is as it was" in result.stderr
    assert (lib / INDEX_NAME).read_bytes() == before and not temporaries(lib)
    assert len(MotionLibrary(lib)) == 1


def test_the_next_import_removes_a_killed_imports_index_temporary(tmp_path):
    lib = tmp_path / "lib"
    args = ["import", "--out", str(lib), "--activities", "walk", "--clips-per-activity", "1", "--quiet"]
    assert CliRunner().invoke(main, args).exit_code == 0
    stale = [lib / f".{INDEX_NAME}.0123abcd.tmp", lib / "clips" / ".builtin_walk_0000_000.npz.89abcdef.tmp"]
    for tmp in stale:
        tmp.write_bytes(b"PAR1 half a table")  # as an import killed while writing leaves them
    assert CliRunner().invoke(main, args).exit_code == 0
    assert not temporaries(lib)
    assert sorted(p.name for p in lib.iterdir()) == ["clips", INDEX_NAME]


# ------------------------------------------------------------------ SIGTERM
def test_sigterm_to_render_is_one_line_exit_143_and_removes_temporaries(tmp_path):
    """SIGTERM to the process group, as ``timeout`` and schedulers send it (its workers get it
    too); the other commands' tests send it to the command alone (which stops its workers)."""
    out = tmp_path / "ds"
    cmd = [*DATA, "render", "--out", str(out), *SLOW_RENDER_ARGS]
    _, started = terminate_when(cmd, lambda p: list(out.glob(".shard-*.tmp")), "writing a shard", group=True)
    assert len(started) >= 2  # its two workers (and the resource tracker), all gone
    assert not temporaries(out)  # (resuming after an interruption: test_robust_runs.py)


def test_sigterm_to_import_is_one_line_exit_143(tmp_path):
    lib = tmp_path / "lib"
    cmd = [*DATA, "import", "--out", str(lib), "--clips-per-activity", "3", "--duration", "20", "--quiet"]
    terminate_when(cmd, lambda p: (lib / ".simxr.lock").exists(), "holding the library's lock")
    assert not temporaries(lib)
    assert not lib.exists() or (lib / INDEX_NAME).exists() and pq.read_table(lib / INDEX_NAME) is not None


def _adt_folder(tmp_path: Path, copies: int = 2) -> Path:
    """``copies`` ADT sequence folders, each the shared sample (its large .vrs linked)."""
    root = tmp_path / "adt"
    for i in range(copies):
        dest = root / f"seq_{i}"
        dest.mkdir(parents=True)
        for name in ADT_FILES:
            shutil.copy(ADT_SAMPLE / name, dest / name)
        (dest / "video.vrs").symlink_to(ADT_SAMPLE / "video.vrs")
    return root


def _workers(proc) -> list:
    return [c for c in children(proc.pid) if "spawn_main" in " ".join(_cmdline(c))]


def _cmdline(process) -> list[str]:
    try:
        return process.cmdline()
    except Exception:  # noqa: BLE001 - it ended meanwhile
        return []


@needs_adt
def test_sigterm_to_adt_shards_is_one_line_exit_143(tmp_path):
    out = tmp_path / "ds"
    cmd = [*DATA, "adt-shards", str(_adt_folder(tmp_path)), "--rig", "aria", "--out", str(out), "--workers", "2"]
    terminate_when(cmd, lambda p: len(_workers(p)) >= 2, "running its workers")
    assert not temporaries(out)


@needs_adt
def test_sigterm_to_fit_smpl_is_one_line_exit_143(tmp_path):
    lib = tmp_path / "lib"
    cmd = [*DATA, "fit-smpl", str(_adt_folder(tmp_path)), "--out", str(lib), "--workers", "2", "--iterations", "5000"]
    terminate_when(cmd, lambda p: len(_workers(p)) >= 2, "running its workers")
    assert not temporaries(lib)


# ------------------------------------------------------------------ verify
@pytest.fixture(scope="module")
def four_shards(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("verify") / "ds"
    cfg = RenderConfig(
        out=out, sequences=4, frames_per_sequence=4, sequences_per_shard=1, render_size=(160, 120), progress=False
    )
    render_dataset(cfg)
    return out


def test_verify_of_a_stopped_run_says_how_many_shards_were_planned(tmp_path, four_shards):
    out = tmp_path / "ds"
    shutil.copytree(four_shards, out)
    meta = json.loads((out / "dataset.json").read_text())
    assert meta["planned_shards"] == 4
    meta.update(complete=False, shards=0, sequences=0, frames=0)  # as the run wrote it while rendering
    (out / "dataset.json").write_text(json.dumps(meta))
    (out / INDEX_NAME).unlink()
    for shard in ("shard-00001.mcap", "shard-00002.mcap", "shard-00003.mcap"):
        (out / shard).unlink()
    result = CliRunner().invoke(main, ["verify", str(out)])
    assert result.exit_code == 1
    assert (
        "BAD dataset.json: the run stopped after 1 of 4 shards, before writing the index; re-run the command to "
        "finish it" in result.output
    )


def test_verify_of_a_dataset_without_its_index_says_how_to_rebuild_it(tmp_path, four_shards):
    out = tmp_path / "ds"
    shutil.copytree(four_shards, out)
    (out / INDEX_NAME).unlink()
    result = CliRunner().invoke(main, ["verify", str(out)])
    assert result.exit_code == 1
    bad = [line for line in result.output.splitlines() if line.startswith("BAD")]
    assert len(bad) == 1 and bad[0].startswith(f"BAD {INDEX_NAME}: missing, though dataset.json says the run finished")
    assert "rebuild it by re-running the same command" in bad[0]
    assert "not a rendered dataset" not in result.output
    cfg = RenderConfig(
        out=out, sequences=4, frames_per_sequence=4, sequences_per_shard=1, render_size=(160, 120), progress=False
    )
    report = render_dataset(cfg)  # what the message says to do: the index is written again, no shard re-rendered
    assert report.shards_kept == 4 and report.shards_written == 0
    assert CliRunner().invoke(main, ["verify", str(out)]).exit_code == 0


# ------------------------------------------------------------------ output size
def test_an_output_size_above_the_render_size_is_refused(tmp_path):
    out = tmp_path / "ds"
    args = ["render", "--out", str(out), "--render-size", "160x120", "--output-size", "320x240", "--sequences", "1"]
    result = CliRunner().invoke(main, [*args, "--quiet"])
    assert result.exit_code == 2
    expected = (
        "--output-size 320x240 is larger than --render-size 160x120: the stored images would be upscaled "
        "renders; give an output size at most the render size"
    )
    assert result.stderr.strip().splitlines() == [f"error: {expected}"]
    assert not out.exists()
    rig_default = CliRunner().invoke(main, ["render", "--out", str(out), "--output-size", "800x600", "--quiet"])
    assert rig_default.exit_code == 2 and "larger than the rig's render size (quest2) 640x480" in rig_default.stderr
