"""ADT ingest and SMPL-24 fitting: the real sample, a synthetic round trip, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from simxr_data.adt.fit_library import fit_adt
from simxr_data.adt.reader import read_sequence
from simxr_data.adt.writer import write_adt_folder
from simxr_data.builtin.generator import generate_clip
from simxr_data.cli import main as cli
from simxr_data.importers.bvh_retarget import import_bvh_clip
from simxr_data.library import MotionLibrary
from simxr_data.rotations import geodesic_angle
from simxr_data.skeleton import JOINT_INDEX as J
from tests.conftest import SHARED

ADT_SAMPLE = SHARED / "data" / "adt_sample"
LIMBS = [J[n] for n in ("L_Hip", "R_Hip", "L_Knee", "R_Knee", "L_Shoulder", "R_Shoulder", "L_Elbow", "R_Elbow")]
# The device at the eyes, looking forward (CPF-like: x left, y up, z forward), in the Head frame.
T_HEAD_DEVICE = np.array([[0.0, 0.0, 1.0, 0.09], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.08], [0.0, 0.0, 0.0, 1.0]])


@pytest.mark.skipif(not ADT_SAMPLE.is_dir(), reason="../shared/data/adt_sample not present")
def test_real_adt_sample_fits(tmp_path):
    seq = read_sequence(ADT_SAMPLE)
    assert seq.joints.shape[1:] == (51, 3) and seq.serial == "1WM103600M1292"
    # Z up: the head is above the feet, the floor near z = 0.
    assert seq.joints[0, 4, 2] - seq.joints[0, 45, 2] > 1.2
    report = fit_adt(ADT_SAMPLE, tmp_path / "lib", workers=1)
    assert report.added == 1 and not report.skipped
    assert report.summary[0]["mean_error_mm"] < 30.0
    lib = MotionLibrary(tmp_path / "lib")
    ((clip_id, clip),) = list(lib.clips())
    assert clip.fps == 30.0 and clip.num_frames == report.summary[0]["frames"]
    assert np.load(tmp_path / "lib" / "fits" / f"{clip_id}.npy").shape == (clip.num_frames, 51)


def _round_trip(tmp_path: Path, clip, name: str):
    folder = write_adt_folder(tmp_path / name, clip, T_HEAD_DEVICE, noise_m=0.01, seed=3)
    fit_adt(folder, tmp_path / f"lib_{name}", workers=1)
    ((_, fitted),) = list(MotionLibrary(tmp_path / f"lib_{name}").clips())
    n = min(fitted.num_frames, clip.num_frames)
    p0, r0 = clip.global_transforms()
    p1, r1 = fitted.global_transforms()
    pos_err = np.linalg.norm(p1[:n] - p0[:n], axis=-1).mean()
    rot_err = np.degrees(geodesic_angle(r0[:n, LIMBS], r1[:n, LIMBS]).mean())
    return pos_err, rot_err


@pytest.mark.parametrize("activity", ["walk", "box"])
def test_synthetic_round_trip_generator(tmp_path, activity):
    """Known SMPL-24 motion -> ADT joints (+1 cm noise) -> fit: joints and limb rotations recovered."""
    clip = generate_clip(activity, seed=4, duration=6.0)
    pos_err, rot_err = _round_trip(tmp_path, clip, activity)
    assert pos_err < 0.015, f"{pos_err * 100:.1f} cm"
    assert rot_err < 10.0, f"{rot_err:.1f} deg"


def test_synthetic_round_trip_cmu(tmp_path, cmu_dir):
    """On CMU motion the joint positions are recovered; limb twist is not compared
    (CMU's 3-DOF knees and elbows twist in ways joint positions cannot show)."""
    clip = import_bvh_clip(cmu_dir / "02_01.bvh")
    pos_err, _ = _round_trip(tmp_path, clip, "cmu")
    assert pos_err < 0.015, f"{pos_err * 100:.1f} cm"


# ------------------------------------------------------------------ bad input
@pytest.fixture
def synthetic_folder(tmp_path) -> Path:
    return write_adt_folder(tmp_path / "seq", generate_clip("wave", seed=1, duration=3.0), T_HEAD_DEVICE)


def _fit_cli(path: Path, out: Path):
    return CliRunner().invoke(cli, ["fit-smpl", str(path), "--out", str(out), "--workers", "1"], catch_exceptions=False)


def test_not_an_adt_folder(tmp_path):
    (tmp_path / "empty").mkdir()
    result = _fit_cli(tmp_path / "empty", tmp_path / "lib")
    assert result.exit_code == 2 and "not an ADT sequence" in result.stderr


def test_missing_skeleton(synthetic_folder, tmp_path):
    (synthetic_folder / "Skeleton_S.json").unlink()
    result = _fit_cli(synthetic_folder, tmp_path / "lib")
    assert result.exit_code == 2 and "skeleton" in result.stderr and "missing" in result.stderr
    assert not (tmp_path / "lib").exists()


def test_skeleton_of_another_device(synthetic_folder, tmp_path):
    assoc = synthetic_folder / "skeleton_aria_association.json"
    data = json.loads(assoc.read_text())
    data["SkeletonMetadata"][0]["AssociatedDeviceSerial"] = "OTHER123"
    assoc.write_text(json.dumps(data))
    result = _fit_cli(synthetic_folder, tmp_path / "lib")
    assert result.exit_code == 2 and "no skeleton is associated" in result.stderr


def test_timestamps_do_not_overlap(synthetic_folder, tmp_path):
    traj = synthetic_folder / "aria_trajectory.csv"
    lines = traj.read_text().splitlines()
    shifted = [lines[0]] + [
        ",".join([p[0], str(int(p[1]) + 3_600_000_000)] + p[2:]) for p in (l.split(",") for l in lines[1:])
    ]
    traj.write_text("\n".join(shifted) + "\n")
    result = _fit_cli(synthetic_folder, tmp_path / "lib")
    assert result.exit_code == 2 and "do not overlap" in result.stderr


def test_nan_joints_are_dropped_or_skipped(tmp_path):
    root = tmp_path / "many"
    clip = generate_clip("reach", seed=2, duration=4.0)
    for name in ("a_good", "b_lost", "c_gap"):
        write_adt_folder(root / name, clip, T_HEAD_DEVICE)
    for name, frames in (("b_lost", slice(None)), ("c_gap", slice(200, 260))):
        path = root / name / "Skeleton_S.json"
        data = json.loads(path.read_text())
        for f in data["frames"][frames]:
            f["joints"][7] = [float("nan")] * 3  # lost tracking of a wrist/elbow
        path.write_text(json.dumps(data))
    result = CliRunner().invoke(
        cli, ["fit-smpl", str(root), "--out", str(tmp_path / "lib"), "--workers", "2"], catch_exceptions=False
    )
    assert result.exit_code == 0
    assert "skipped b_lost" in result.stderr
    ids = MotionLibrary(tmp_path / "lib").ids
    assert any(i.startswith("adt_a_good") for i in ids) and not any("b_lost" in i for i in ids)
    assert sum("c_gap" in i for i in ids) == 2  # split at the tracking gap
