"""The report's per-sequence media from real tiny evaluations: trajectories sidecar,
error over time, contact sheet, video (MP4 + GIF), and the page in headless Chromium.

One untrained (seeded) headset-only SimXR student runs closed loop on the session's
tiny quest2 dataset (3 sequences x 24 frames). A second, non-physics method is the ground truth plus seeded noise, scored like
UnrealEgo (no qpos), to cover the estimate-only path.
"""

from __future__ import annotations

import io
import json
import re
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from PIL import Image

from simxr_bench.cli import main as bench_main
from simxr_bench.eval.method import MethodTable, evaluate_method, score_episodes
from simxr_bench.eval.sidecar import encode_episodes, read_episodes, sidecar_path
from simxr_bench.policies.simxr.config import SimXRConfig
from simxr_bench.policies.simxr.model import SimXRNet
from simxr_bench.policies.simxr.policy import SimXRPolicy
from simxr_bench.report.episodes import METHOD_COLOURS, MethodTrack, frame_errors_mm
from simxr_bench.report.error_plot import error_over_time_png
from simxr_bench.report.sequence import load_truth
from simxr_bench.report.tables import load_results
from simxr_bench.rollout.policy import PolicyEpisode
from simxr_bench.sensors import SensorStream
from simxr_data.dataset import Dataset
from simxr_data.skeleton import EVAL_JOINTS
from tests.simxr_bench.report.fixtures import report_error

SECTIONS = ("table2", "table3", "table4", "table5", "table_a1", "table_a3", "table_a4", "sequence")


@pytest.fixture(scope="module")
def runs(tmp_path_factory, quest_dir) -> dict[str, Path]:
    """Two saved evaluations: runs/simxr/test.json (physics) and runs/estimate/test.json."""
    root = tmp_path_factory.mktemp("report_media")
    stream = SensorStream(quest_dir)
    names = stream.split("all")
    torch.manual_seed(0)
    config = SimXRConfig(backbone="small", mlp=(32, 32), vision=False, views=4, image_size=stream.image_shape[1:])
    table = evaluate_method(stream, SimXRPolicy(SimXRNet(config)), names, envs=3, workers=0, progress=False)
    table.source = {"checkpoint": str(root / "simxr" / "checkpoint.pt"), "split": "all", "dataset": stream.identity()}
    table.model = {"size_mb": 0.1, "physics": True, "config": config.to_dict(), "train_config": {}}
    (root / "simxr").mkdir()
    table.save(root / "simxr" / "test.json")

    rng = np.random.default_rng(0)
    eps = [
        PolicyEpisode(
            n, stream.frames(n), stream.sensors(n).joints + rng.normal(0, 0.03, (stream.frames(n), 24, 3)), None, 0
        )
        for n in names
    ]
    rows, per_joint, analysis = score_episodes(eps, stream)
    rows = [replace(r, succ=None, g_mpjpe=None) for r in rows if r.label == "all" and r.scoring == "until fall"]
    est = MethodTable(
        "unrealego",
        {"checkpoint": str(root / "estimate" / "checkpoint.pt"), "split": "all", "dataset": stream.identity()},
        rows,
        per_joint,
        analysis,
        {"frames_per_second": 1.0},
        [{"name": e.name, "frames": e.frames} for e in eps],
        {"size_mb": 0.1, "physics": False, "config": {"backbone": "small"}},
        trajectories=eps,
    )
    (root / "estimate").mkdir()
    est.save(root / "estimate" / "test.json")
    return {
        "simxr": root / "simxr" / "test.json",
        "estimate": root / "estimate" / "test.json",
        "root": root,
        "table": table,
    }


@pytest.fixture(scope="module")
def report(runs) -> Path:
    out = runs["root"] / "report"
    res = CliRunner().invoke(
        bench_main, ["report", str(runs["simxr"].parent), str(runs["estimate"]), "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    return out


def test_sidecar_round_trip(runs, quest_dir):
    path = runs["simxr"]
    data = json.loads(path.read_text())
    record = data["episodes_file"]
    assert record["name"] == "test.episodes.npz" and sidecar_path(path).is_file() and record["episodes"] == 3
    assert "positions" not in path.read_text() and path.stat().st_size < 20_000  # the arrays are in the sidecar
    back = read_episodes(path, record)
    table = runs["table"]
    assert [e.name for e in back] == [e.name for e in table.trajectories] == [e["name"] for e in data["episodes"]]
    for a, b in zip(back, table.trajectories):
        assert (a.frames, a.fall_frame, a.resets) == (b.frames, b.fall_frame, b.resets)
        assert a.positions.shape == (b.frames, 24, 3) and a.qpos.shape == (b.frames, 76)
        np.testing.assert_allclose(a.positions, b.positions, atol=1e-6)
        np.testing.assert_allclose(a.qpos, b.qpos, atol=1e-5)
    assert encode_episodes(table.trajectories) == sidecar_path(path).read_bytes()  # deterministic
    est = read_episodes(runs["estimate"], json.loads(runs["estimate"].read_text())["episodes_file"])
    assert all(e.qpos is None and e.fall_frame is None for e in est)


def test_projection_matches_the_datasets_joint_pixels(runs, quest_dir):
    (result,) = load_results([runs["simxr"]])
    name = Dataset(quest_dir).sequence_ids[0]
    truth, note = load_truth(result, name)
    assert note is None and truth.num_frames == 24
    uv_labels = Dataset(quest_dir).sequence(name)["uv"]  # [T, V, 24, 2] written by the renderer
    for v, cam in enumerate(truth.cameras):
        uv, ok = cam.project(truth.joints[5], truth.headset_pose[5])
        inside = ok & Dataset(quest_dir).sequence(name)["in_frame"][5, v]
        np.testing.assert_allclose(uv[inside], uv_labels[5, v][inside], atol=1e-3)
    dist = truth.headset_distance(truth.reference_qpos)  # the reference's own headset is the recorded one
    assert dist.max() < 1e-3


def test_error_over_time_marks_a_fall(runs, quest_dir):
    (result,) = load_results([runs["simxr"]])
    truth, _ = load_truth(result, Dataset(quest_dir).sequence_ids[0])
    qpos = truth.reference_qpos.copy()
    qpos[12:, 2] -= 0.7  # the pelvis sinks 0.7 m from frame 12: the headset is 0.7 m off
    moved = truth.joints.copy()
    moved[12:, :, 2] -= 0.7
    fell = MethodTrack(result, "fell", METHOD_COLOURS[0], PolicyEpisode(truth.name, 24, moved, 12, 1, qpos))
    assert np.allclose(truth.headset_distance(qpos)[12:], 0.7) and truth.headset_distance(qpos)[:12].max() < 1e-3
    np.testing.assert_allclose(frame_errors_mm(moved, truth.joints, EVAL_JOINTS)[12:], 700.0)
    png = error_over_time_png(truth, [fell])
    assert Image.open(io.BytesIO(png)).format == "PNG"


def test_media_files_are_valid(report, runs):
    assert {
        "error_over_time.png",
        "contact_sheet.png",
        "per_joint_pa_mpjpe.png",
        "video.gif",
        "video.mp4",
        "table3.csv",
    } <= {p.name for p in report.iterdir()}
    sheet = Image.open(report / "contact_sheet.png")
    assert sheet.format == "PNG" and sheet.size[0] == 4 * 2 * 160 and sheet.size[1] > 4 * 2 * 120  # 4 frames x 4 cams
    assert Image.open(report / "error_over_time.png").format == "PNG"
    gif = Image.open(report / "video.gif")
    assert gif.format == "GIF" and gif.n_frames == 24 and gif.size == (640, 240)
    probe = (
        subprocess.run(
            [
                "ffprobe",
                "-v",
                "error",
                "-count_frames",
                "-select_streams",
                "v:0",
                "-show_entries",
                "stream=codec_name,pix_fmt,nb_read_frames",
                "-of",
                "json",
                str(report / "video.mp4"),
            ],
            capture_output=True,
            text=True,
            check=True,
        )
        if shutil.which("ffprobe")
        else None
    )
    if probe is not None:
        stream = json.loads(probe.stdout)["streams"][0]
        assert (stream["codec_name"], stream["pix_fmt"], int(stream["nb_read_frames"])) == ("h264", "yuv420p", 24)
    else:
        import cv2

        cap = cv2.VideoCapture(str(report / "video.mp4"))
        assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 24
    page, md = (report / "report.html").read_text(), (report / "report.md").read_text()
    first = json.loads(runs["simxr"].read_text())["episodes"][0]["name"]
    assert f"Sequence {first}" in page and f"Sequence {first}" in md
    assert "data:video/mp4;base64," in page and "data:image/gif;base64," in page
    assert "<img alt='contact_sheet' src='data:image/png;base64," in page
    assert not re.findall(r"""src=['"](?!data:)""", page)  # self-contained: every asset inline
    assert "![video](video.gif)" in md and "(video.mp4)" in md and "![contact_sheet](contact_sheet.png)" in md


def _chromium() -> str | None:
    return next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)


def _browse(exe: str, page: Path, profile: Path) -> tuple[str, dict[str, str]]:
    """The DOM headless Chromium ends with, and the page's own asset check (<body> data-*)."""
    cmd = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--mute-audio",
        "--no-first-run",
        f"--user-data-dir={profile}",
        "--virtual-time-budget=15000",
        "--dump-dom",
        page.as_uri(),
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    body = re.search(r"<body([^>]*)>", res.stdout)
    assert body, res.stderr[-2000:]
    attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', body.group(1)))
    assert attrs.get("check") == "done", attrs
    return res.stdout, attrs


def test_report_html_in_headless_chromium(report, tmp_path):
    exe = _chromium()
    if exe is None:
        pytest.skip("no chromium binary (bash scripts/setup.sh --dev installs it)")
    page = (report / "report.html").read_text()
    broken = tmp_path / "broken.html"  # the check itself: a damaged image and video are counted
    broken.write_text(
        page.replace("src='data:image/png;base64,", "src='data:image/png;base64,AAAA", 1).replace(
            "src='data:video/mp4;base64,", "src='data:video/mp4;base64,AAAA", 1
        )
    )
    _, attrs = _browse(exe, broken, tmp_path / "profile")
    assert (attrs["broken-images"], attrs["video-fallbacks"]) == ("1", "1"), attrs  # the GIF shown instead
    dom, attrs = _browse(exe, report / "report.html", tmp_path / "profile")
    assert int(attrs["images"]) == 3 and attrs["broken-images"] == "0", attrs
    assert (attrs["videos"], attrs["broken-videos"], attrs["video-fallbacks"]) == ("1", "0", "0"), attrs  # MP4 decoded
    sections = dict(re.findall(r'<section id="(\w+)">(.*?)</section>', dom, re.DOTALL))
    assert set(SECTIONS) <= set(sections), sorted(sections)
    for key in SECTIONS[:-1]:
        assert "<table>" in sections[key], key  # at least the paper's table
    assert "<table>" in sections["table2"].split("<h3>The paper")[0]  # the measured rows shown


def test_mismatched_sidecar_and_unknown_names_are_one_line_errors(runs, tmp_path):
    run = tmp_path / "copy"
    shutil.copytree(runs["simxr"].parent, run)
    out = ["--out", str(tmp_path / "r"), "--no-video"]
    assert "--sequence nope" in report_error(["report", str(run), "--sequence", "nope", *out])
    assert "--video-run nope" in report_error(["report", str(run), "--video-run", "nope", *out])
    assert "no simulation" in report_error(["report", str(runs["estimate"]), "--video-run", "estimate", *out])
    other = read_episodes(runs["estimate"], json.loads(runs["estimate"].read_text())["episodes_file"])
    (run / "test.episodes.npz").write_bytes(encode_episodes(other))  # another evaluation's sidecar
    assert "does not belong to test.json" in report_error(["report", str(run), *out])
    (run / "test.episodes.npz").unlink()
    assert "missing" in report_error(["report", str(run), *out])


def test_without_sidecar_or_dataset_the_report_says_so(runs, tmp_path):
    data = json.loads(runs["simxr"].read_text())
    old = tmp_path / "old.json"
    old.write_text(json.dumps({k: v for k, v in data.items() if k != "episodes_file"}))
    moved = tmp_path / "moved" / "test.json"
    moved.parent.mkdir()
    shutil.copy(sidecar_path(runs["simxr"]), sidecar_path(moved))
    data["source"]["dataset"]["root"] = str(tmp_path / "not_here")
    moved.write_text(json.dumps(data))
    out = tmp_path / "r"
    res = CliRunner().invoke(bench_main, ["report", str(old), str(moved), "--out", str(out)])
    assert res.exit_code == 0, res.output
    notes = [x for x in res.output.splitlines() if x.startswith("note:")]
    assert len(notes) == 2 and "no trajectories sidecar" in notes[0] and "not on this machine" in notes[1]
    assert not (out / "error_over_time.png").exists() and not (out / "video.gif").exists()
    assert "no trajectories sidecar" in (out / "report.md").read_text()
