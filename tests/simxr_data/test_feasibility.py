"""Motion feasibility on a flat floor (simxr_data.feasibility): the shared CMU clips, the
built-in generator, synthetic cases, the library index's columns, ``info --check`` and
``--feasible-only``."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from simxr_data.builtin.generator import ACTIVITY_NAMES, generate_clip
from simxr_data.cli import main as data_cli
from simxr_data.feasibility import (
    FeasibilityFlag,
    check_feasibility,
    clip_feasibility,
    flags_from_json,
    flags_to_json,
)
from simxr_data.importers.import_motions import import_motions
from simxr_data.library import INDEX_NAME, LibraryEntry, MotionLibrary
from simxr_data.motion import MotionClip
from simxr_data.skeleton import JOINT_INDEX

# The CMU clips a humanoid cannot follow on a flat floor: 01_08 climbs a playground
# frame, sits on it and hangs from it (both pieces); 03_01 walks over blocks.
CMU_INFEASIBLE = {"bvh_01_08_000", "bvh_01_08_001", "bvh_03_01_000"}
FOLLOWABLE_WORDS = ("walk", "run", "jump", "dance")


def _codes(flags: list[FeasibilityFlag]) -> set[str]:
    return {f.code for f in flags}


# ------------------------------------------------------------------ the shared CMU clips
@pytest.fixture(scope="module")
def cmu_library(tmp_path_factory, cmu_dir) -> MotionLibrary:
    out = tmp_path_factory.mktemp("feasibility") / "cmu"
    import_motions("bvh", out, [cmu_dir], progress=False)
    return MotionLibrary(out)


def test_cmu_flags(cmu_library):
    rows = list(cmu_library.rows())
    flagged = {r["id"] for r in rows if not r["feasible"]}
    assert flagged == CMU_INFEASIBLE
    for r in rows:  # no walk, run, jump or dance is flagged (03_01 is "walk on uneven terrain")
        if any(w in r["activity"] for w in FOLLOWABLE_WORDS) and "uneven" not in r["activity"]:
            assert r["feasible"], (r["id"], r["feasibility"])
    for clip_id in CMU_INFEASIBLE:
        flags = cmu_library.feasibility(clip_id)
        assert "supported" in _codes(flags)  # held up off the floor for seconds
        assert all(0 <= f.first <= f.last and f.reason for f in flags)
    lifted = max(f.seconds for f in cmu_library.feasibility("bvh_01_08_001") if f.code == "supported")
    assert lifted > 5.0  # sits and hangs on the frame for most of the piece


def test_index_columns(cmu_library):
    table = pq.read_table(cmu_library.index_path)
    assert {"feasible", "feasibility"} <= set(table.column_names)
    assert table.schema.metadata[b"simxr.index_version"] == b"2"
    for r in cmu_library.rows():
        flags = flags_from_json(r["feasibility"])
        assert r["feasible"] == (not flags)
        assert flags_to_json(flags) == r["feasibility"]


# ------------------------------------------------------------------ the built-in generator
@pytest.mark.parametrize("seed", [0, 1])
def test_builtin_clips_are_feasible(seed):
    for activity in ACTIVITY_NAMES:
        clip = generate_clip(activity, seed=seed, duration=8.0)
        assert clip_feasibility(clip) == [], activity


# ------------------------------------------------------------------ synthetic cases
def _walk() -> MotionClip:
    return generate_clip("walk", seed=0, duration=4.0)


def _seated(lift: float, frames: int = 90) -> MotionClip:
    """Sitting still (thighs level, shanks vertical, arms down), soles ``lift`` m above the floor."""
    q = np.tile([0.0, 0.0, 0.0, 1.0], (frames, 24, 1))
    for side, sign in (("L", 1.0), ("R", -1.0)):
        q[:, JOINT_INDEX[f"{side}_Hip"]] = Rotation.from_euler("y", -90, degrees=True).as_quat()
        q[:, JOINT_INDEX[f"{side}_Knee"]] = Rotation.from_euler("y", 90, degrees=True).as_quat()
        q[:, JOINT_INDEX[f"{side}_Shoulder"]] = Rotation.from_euler("x", -sign * 75, degrees=True).as_quat()
    clip = MotionClip(30.0, np.zeros((frames, 3)), q)
    pos, rot = clip.global_transforms()
    root = np.zeros((frames, 3))
    root[:, 2] = lift - clip.skeleton.sole_positions(pos, rot)[..., 2].min()
    return MotionClip(30.0, root, q)


def test_lifted_clip_stands_above_the_floor():
    walk = _walk()
    flags = clip_feasibility(replace(walk, root_translation=walk.root_translation + [0.0, 0.0, 0.5]))
    stance = [f for f in flags if f.code == "stance_height"]
    assert stance and "0.50 m above" in stance[0].reason and stance[0].seconds > 3.5
    assert "supported" in _codes(flags)
    sunk = clip_feasibility(replace(walk, root_translation=walk.root_translation - [0.0, 0.0, 0.2]))
    assert any(f.code == "stance_height" and "below the floor" in f.reason for f in sunk)


def test_seated_clips():
    on_bench = clip_feasibility(_seated(lift=0.3))  # legs hanging off a bench
    assert "supported" in _codes(on_bench)
    supported = next(f for f in on_bench if f.code == "supported")
    assert (supported.first, supported.last) == (0, 89) and "sitting" in supported.reason
    on_chair = clip_feasibility(_seated(lift=0.0))  # feet on the floor, the seat not simulated
    assert _codes(on_chair) == {"object_contact"}


def test_a_long_jump_flight_is_not_a_supported_phase():
    """0.9 s of free fall (0.99 m of rise) passes; the same 0.9 s held still in the air does not."""
    walk = _walk()
    n, fps = walk.num_frames, walk.fps
    t = np.arange(n) / fps - 1.0  # flight from t = 0 to 0.9 s
    flight = np.where((t > 0) & (t < 0.9), 0.5 * 9.81 * 0.9 * t - 0.5 * 9.81 * t**2, 0.0)
    still = replace(
        walk,
        local_quats=np.repeat(walk.local_quats[:1], n, axis=0),
        root_translation=np.repeat(walk.root_translation[:1], n, axis=0),
    )
    jump = replace(still, root_translation=still.root_translation + np.c_[0 * t, 0 * t, flight])
    assert "supported" not in _codes(clip_feasibility(jump))
    hover = replace(still, root_translation=still.root_translation + np.c_[0 * t, 0 * t, 0.4 * (flight > 0.2)])
    assert "supported" in _codes(clip_feasibility(hover))


def test_joints_only_and_bad_input():
    walk = _walk()
    pos = walk.joint_positions()
    assert check_feasibility(pos, walk.fps) == []
    assert _codes(check_feasibility(pos + [0.0, 0.0, 0.5], walk.fps)) == {"stance_height", "supported"}
    from simxr_data.errors import InputError

    with pytest.raises(InputError):
        check_feasibility(pos[:, :20], walk.fps)
    with pytest.raises(InputError):
        flags_from_json("[{]")


# ------------------------------------------------------------------ library, info, --feasible-only
@pytest.fixture
def small_library(tmp_path) -> Path:
    """A library of one walk (2 s) and the same walk lifted 0.5 m (infeasible)."""
    walk = generate_clip("walk", seed=0, duration=2.0)
    lifted = replace(walk, root_translation=walk.root_translation + [0.0, 0.0, 0.5])
    MotionLibrary.open_or_create(tmp_path / "lib").add(
        [LibraryEntry("walk", walk, "builtin", "", "a"), LibraryEntry("lifted", lifted, "builtin", "", "b")]
    )
    return tmp_path / "lib"


def test_info_and_check(small_library):
    res = CliRunner().invoke(data_cli, ["info", str(small_library)], catch_exceptions=False)
    assert "feasible on a flat floor: 1 of 2 (flagged: lifted)" in res.output
    res = CliRunner().invoke(data_cli, ["info", str(small_library), "--check"], catch_exceptions=False)
    assert res.exit_code == 0
    assert "lifted: infeasible on a flat floor" in res.output
    assert "stance_height frames 0-60 (2.0 s): a foot rests on something" in res.output
    assert "feasibility: 1 feasible, 1 flagged" in res.output and "walk: infeasible" not in res.output


def test_version_1_index_is_read_with_feasibility_computed(small_library):
    index = small_library / INDEX_NAME
    table = pq.read_table(index)
    pq.write_table(
        table.drop(["feasible", "feasibility"]).replace_schema_metadata(
            {b"simxr.split_seed": b"0", b"simxr.index_version": b"1"}
        ),
        index,
    )
    lib = MotionLibrary(small_library)
    assert not lib.has_feasibility
    assert _codes(lib.feasibility("lifted")) == {"stance_height", "supported"} and lib.feasibility("walk") == []
    assert [i for i, _ in lib.clips(feasible_only=True)] == ["walk"]
    res = CliRunner().invoke(data_cli, ["info", str(small_library)], catch_exceptions=False)
    assert "feasible on a flat floor: unknown" in res.output
    lib.add([LibraryEntry("walk2", generate_clip("walk", seed=1, duration=2.0), "builtin", "", "c")])
    rows = {r["id"]: r for r in MotionLibrary(small_library).rows()}  # rewritten: every row has them now
    assert rows["lifted"]["feasible"] is False and rows["walk"]["feasible"] is True and rows["walk2"]["feasible"]


def test_eval_imitator_feasible_rows_and_feasible_only(small_library, tmp_path):
    from simxr_bench.cli import main as bench_cli

    out = tmp_path / "table.json"
    args = ["eval", "imitator", "--library", str(small_library), "--workers", "1", "--quiet"]
    res = CliRunner().invoke(bench_cli, args + ["--out", str(out)], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    rows = {r["label"]: r for r in data["rows"]}
    assert rows["all"]["sequences"] == 2 and rows["feasible"]["sequences"] == 1
    assert "feasible, successful" in rows and "1 of 2 feasible" in data["source"]
    assert {e["name"]: e["feasible"] for e in data["episodes"]} == {"walk": True, "lifted": False}
    res = CliRunner().invoke(bench_cli, args + ["--feasible-only", "--out", str(out)], catch_exceptions=False)
    data = json.loads(out.read_text())
    assert [e["name"] for e in data["episodes"]] == ["walk"] and data["rows"][0]["sequences"] == 1
    assert "feasible only: 1 of 2" in data["source"] and "feasible" not in {r["label"] for r in data["rows"]}


def test_method_rows_over_feasible_sequences():
    """score_episodes adds the feasible rows when a dataset's ground truth holds an infeasible sequence."""
    from types import SimpleNamespace

    from simxr_bench.eval.method import score_episodes
    from simxr_bench.rollout.policy import PolicyEpisode

    walk = generate_clip("walk", seed=0, duration=2.0).joint_positions()
    truth = {"walk": walk, "lifted": walk + [0.0, 0.0, 0.5]}
    sensors = {
        n: SimpleNamespace(joints=j, in_frame=np.ones((len(j), 2, 24), bool), visible=np.ones((len(j), 2, 24), bool))
        for n, j in truth.items()
    }
    stream = SimpleNamespace(sensors=sensors.__getitem__, dataset=SimpleNamespace(info=lambda n: {"fps": 30.0}))
    episodes = [PolicyEpisode(n, len(j), j + 0.01, None, 0) for n, j in truth.items()]
    rows, _, _ = score_episodes(episodes, stream)
    by_label = {(r.label, r.scoring, r.joints): r for r in rows}
    assert by_label[("feasible", "until fall", 11)].sequences == 1
    assert by_label[("all", "until fall", 11)].sequences == 2


def _flat(options: dict) -> list[str]:
    """``{"--name": value}`` as command-line arguments."""
    return [str(x) for pair in options.items() for x in pair]


def test_methods_train_and_evaluate_on_feasible_sequences_only(small_library, tmp_path):
    """--feasible-only on a rendered dataset: train simxr sees the walk alone, eval scores it alone."""
    from simxr_bench.cli import main as bench_cli
    from simxr_bench.sensors import SensorStream

    ds, run = tmp_path / "ds", tmp_path / "run"
    res = CliRunner().invoke(
        data_cli,
        ["render", "--motions", str(small_library), "--out", str(ds), "--render-size", "160x120", "--quiet"],
        catch_exceptions=False,
    )
    assert res.exit_code == 0, res.output
    stream = SensorStream(ds)
    assert stream.split("train") == ["lifted", "walk"] and stream.split("train", feasible_only=True) == ["walk"]
    tiny = {"--backbone": "small", "--epochs": 1, "--envs": 1, "--horizon": 4, "--minibatch": 4, "--mini-epochs": 1}
    tiny |= {"--eval-every": 0, "--workers": 0, "--dataset": ds, "--out": run}
    res = CliRunner().invoke(
        bench_cli, ["train", "simxr", "--feasible-only", "--no-vision", "--quiet", *_flat(tiny)], catch_exceptions=False
    )
    assert res.exit_code == 0 and "1 training sequences" in res.output, res.output
    out = tmp_path / "eval.json"
    scored = {"--checkpoint": run, "--dataset": ds, "--split": "all", "--envs": 1, "--workers": 0, "--out": out}
    res = CliRunner().invoke(
        bench_cli, ["eval", "simxr", "--feasible-only", "--quiet", *_flat(scored)], catch_exceptions=False
    )
    data = json.loads(out.read_text())
    assert res.exit_code == 0 and [e["name"] for e in data["episodes"]] == ["walk"], res.output
    assert data["source"]["feasible_only"] is True
