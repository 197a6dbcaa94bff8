"""Motion library, the import pipeline and the CLI on real files; bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from simxr_data.cli import main as cli
from simxr_data.importers.amass import import_amass_clip
from simxr_data.importers.import_motions import BuiltinSpec, import_motions
from simxr_data.library import MotionLibrary, assign_split, sha256_file
from simxr_data.skeleton import JOINT_INDEX as J

SOME_CMU = ("02_01.bvh", "10_01.bvh", "13_10.bvh")  # both conventions; 13_10 is long


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _run(*args: str):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


@pytest.fixture
def cmu_subset(tmp_path, cmu_dir) -> Path:
    folder = tmp_path / "cmu"
    folder.mkdir()
    for name in SOME_CMU + ("INDEX.tsv",):
        shutil.copy(cmu_dir / name, folder / name)
    return folder


def test_split_is_seeded_and_8_to_2():
    ids = [f"seq_{i:03d}" for i in range(50)]
    a, b = assign_split(ids, seed=0), assign_split(list(reversed(ids)), seed=0)
    assert a == b
    assert sum(v == "test" for v in a.values()) == 10
    assert assign_split(ids, seed=1) != a


def test_import_bvh_index_and_rerun(tmp_path, cmu_subset):
    lib_dir = tmp_path / "lib"
    report = import_motions("bvh", lib_dir, [cmu_subset], progress=False)
    assert report.clips == 3 and report.added == report.sequences >= 4  # 13_10 splits in two
    table = pq.read_table(lib_dir / "index.parquet")
    assert set(table.column_names) >= {"id", "source", "frames", "duration", "split", "activity", "checksum"}
    lib = MotionLibrary(lib_dir)
    for row in lib.rows():
        assert row["frames"] <= 450 and row["fps"] == 30.0
        assert row["split"] in ("train", "test")
        assert sha256_file(lib_dir / row["file"]) == row["checksum"]
    assert any("walk" in r["activity"] for r in lib.rows())  # from INDEX.tsv beside the files
    before = _snapshot(lib_dir)
    again = import_motions("bvh", lib_dir, [cmu_subset], progress=False)
    assert again.added == 0 and again.skipped == report.sequences
    assert _snapshot(lib_dir) == before  # nothing added twice, nothing rewritten


def test_builtin_import_is_deterministic(tmp_path):
    spec = BuiltinSpec(activities=("walk", "wave"), clips_per_activity=2, seed=5, duration=6.0)
    import_motions("builtin", tmp_path / "a", builtin=spec, progress=False)
    import_motions("builtin", tmp_path / "b", builtin=spec, progress=False)
    assert _snapshot(tmp_path / "a") == _snapshot(tmp_path / "b")
    lib = MotionLibrary(tmp_path / "a")
    assert len(lib) == 4 and {r["activity"] for r in lib.rows()} == {"walk", "wave"}


def test_split_seed_changes_split(tmp_path):
    spec = BuiltinSpec(activities=("walk", "wave", "box", "squat", "reach"), clips_per_activity=2, duration=4.0)
    import_motions("builtin", tmp_path / "a", builtin=spec, split_seed=0, progress=False)
    lib = MotionLibrary(tmp_path / "a")
    first = {r["id"]: r["split"] for r in lib.rows()}
    assert sum(v == "test" for v in first.values()) == 2
    lib.resplit(7)
    assert {r["id"]: r["split"] for r in MotionLibrary(tmp_path / "a").rows()} != first
    assert MotionLibrary(tmp_path / "a").split_seed == 7


def test_extending_a_library_keeps_the_split_of_its_sequences(tmp_path):
    """A second import into a library splits its own sequences 8:2 and moves none of the
    sequences already there to the other side; resplit draws them all again."""
    first = BuiltinSpec(activities=("walk", "wave", "box", "squat", "reach"), clips_per_activity=2, duration=4.0)
    import_motions("builtin", tmp_path / "lib", builtin=first, progress=False)
    before = {r["id"]: r["split"] for r in MotionLibrary(tmp_path / "lib").rows()}
    more = BuiltinSpec(activities=("jog", "kick", "lunge", "turn", "point"), clips_per_activity=2, duration=4.0)
    import_motions("builtin", tmp_path / "lib", builtin=more, progress=False)
    lib = MotionLibrary(tmp_path / "lib")
    after = {r["id"]: r["split"] for r in lib.rows()}
    assert len(after) == 20 and {i: after[i] for i in before} == before
    added = [after[i] for i in after if i not in before]
    assert len(added) == 10 and added.count("test") == 2
    # resplit draws all twenty together
    lib.resplit(lib.split_seed)
    redrawn = {r["id"]: r["split"] for r in MotionLibrary(tmp_path / "lib").rows()}
    assert list(redrawn.values()).count("test") == 4 and redrawn == assign_split(list(redrawn), lib.split_seed)


# ---------------------------------------------------------------- AMASS
def _write_amass(path: Path, poses: np.ndarray, trans: np.ndarray, fps_key="mocap_framerate", **extra):
    np.savez(path, poses=poses, trans=trans, **{fps_key: np.array(60.0)}, **extra)


def test_amass_npz_maps_smpl_joints(tmp_path):
    n = 61
    poses = np.zeros((n, 156))  # SMPL-H layout
    # Root: SMPL's canonical frame (Y up, facing +Z) turned to Z up facing +X.
    poses[:, :3] = Rotation.from_matrix([[0, 0, 1], [1, 0, 0], [0, 1, 0]]).as_rotvec()
    poses[:, 4 * 3 + 0] = np.pi / 2  # SMPL joint 4 = left knee, flexed 90 deg about its x (lateral) axis
    trans = np.column_stack([np.linspace(0, 1, n), np.zeros(n), np.full(n, 0.9)])
    path = tmp_path / "sub1" / "walk_poses.npz"
    path.parent.mkdir()
    _write_amass(path, poses, trans, fps_key="mocap_frame_rate", betas=np.zeros(16))
    clip = import_amass_clip(path)
    assert clip.fps == 30.0 and clip.num_frames == 31
    pos, _ = clip.global_transforms()
    knee, ankle, hip = pos[0, J["L_Knee"]], pos[0, J["L_Ankle"]], pos[0, J["L_Hip"]]
    assert knee[2] < hip[2] - 0.3  # thigh still points down
    assert ankle[0] < knee[0] - 0.3 and abs(ankle[2] - knee[2]) < 0.05  # shin points backwards
    assert pos[0, J["L_Hip"], 1] > pos[0, J["R_Hip"], 1]  # left is +y
    assert pos[0, J["Head"], 2] > pos[0, J["Pelvis"], 2] + 0.4  # upright
    np.testing.assert_allclose(np.diff(clip.root_translation[:, 0]), 1 / 30, atol=1e-9)
    assert clip.metadata["subject"] == "sub1"


def test_amass_round_trip_of_library_clip(tmp_path):
    """Our clip -> AMASS npz (inverse mapping written here) -> import: same joints."""
    from simxr_data.builtin.generator import generate_clip
    from simxr_data.importers.amass import SMPL_INDEX, SMPL_MEAN_PELVIS

    clip = generate_clip("box", seed=1, duration=3.0)
    P = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    local = Rotation.from_quat(clip.local_quats.reshape(-1, 4)).as_matrix().reshape(-1, 24, 3, 3)
    smpl = np.empty_like(local)
    for ours, theirs in enumerate(SMPL_INDEX):
        smpl[:, theirs] = P.T @ local[:, ours] @ P
    smpl[:, 0] = local[:, 0] @ P
    poses = Rotation.from_matrix(smpl.reshape(-1, 3, 3)).as_rotvec().reshape(-1, 72)
    path = tmp_path / "box.npz"
    np.savez(path, poses=poses, trans=clip.root_translation - SMPL_MEAN_PELVIS, mocap_framerate=np.array(30.0))
    back = import_amass_clip(path)
    np.testing.assert_allclose(back.joint_positions(), clip.joint_positions(), atol=1e-6)


# ---------------------------------------------------------------- bad input
BAD_BVH = {
    "unknown_channel": lambda t: t.replace("Xrotation", "Wrotation", 1),
    "truncated": lambda t: t[: int(len(t) * 0.8)],
    "nan": lambda t: _nan_in_frames(t),
    "zero_frames": lambda t: t.replace("Frames: 344", "Frames: 0"),
    "unknown_joints": lambda t: t.replace("LeftUpLeg", "LThighbone").replace("RightForeArm", "RElbowPart"),
}


def _nan_in_frames(text: str) -> str:
    head, frames = text.split("Frame Time:", 1)
    lines = frames.splitlines()
    values = lines[5].split()
    values[7] = "nan"
    lines[5] = " ".join(values)
    return head + "Frame Time:" + "\n".join(lines)


@pytest.mark.parametrize("case", sorted(BAD_BVH))
def test_bad_bvh_exits_2_and_leaves_library_untouched(tmp_path, cmu_dir, case):
    lib = tmp_path / "lib"
    spec = ["import", "--out", str(lib), "--quiet"]
    spec += ["--activities", "wave", "--clips-per-activity", "1", "--duration", "3"]  # one 3 s clip
    assert _run(*spec).exit_code == 0
    before = _snapshot(lib)
    folder = tmp_path / "in"
    folder.mkdir()
    shutil.copy(cmu_dir / "02_01.bvh", folder / "02_01.bvh")  # a good file too
    bad = folder / "broken.bvh"
    bad.write_text(BAD_BVH[case]((cmu_dir / "02_01.bvh").read_text()))
    result = _run("import", "--source", "bvh", str(folder), "--out", str(lib), "--quiet")
    assert result.exit_code == 2
    message = result.stderr.strip()
    assert message.startswith("error: ") and "broken.bvh" in message and "\n" not in message
    assert _snapshot(lib) == before
    if case == "unknown_joints":
        assert "L_Hip" in message and "R_Elbow" in message  # names what it could not map


def test_bad_amass_and_bad_output_folder(tmp_path):
    path = tmp_path / "bad.npz"
    np.savez(path, poses=np.zeros((10, 72)))
    result = _run("import", "--source", "amass", str(path), "--out", str(tmp_path / "lib"), "--quiet")
    assert result.exit_code == 2 and "trans" in result.stderr and "mocap_framerate" in result.stderr
    assert not (tmp_path / "lib").exists()

    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    result = _run("import", "--out", str(other), "--quiet")
    assert result.exit_code == 2 and "other content" in result.stderr
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]


def test_cli_help_lists_commands():
    out = _run("--help").output
    for command in ("import", "info", "rig"):
        assert command in out
    info = _run("import", "--help").output
    assert "--source" in info and "builtin" in info
