"""``simxr-data realism`` end to end: the VRS reader on the real ADT sample, a render with the
calibrated Aria sensor model against it, the report section, and bad sources refused."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from simxr_bench.report.realism import realism_section
from simxr_data.adt.shards import AdtShardConfig, write_adt_shards
from simxr_data.cli import main
from simxr_data.dataset import Dataset
from simxr_data.realism.run import measure
from simxr_data.realism.sources import real_source, stored_cameras, vrs_source
from simxr_data.realism.stats import frame_stats
from simxr_data.render import RenderConfig, render_dataset
from simxr_data.rig import load_rig
from tests.conftest import SHARED

ADT_VRS = SHARED / "data" / "adt_sample" / "video.vrs"
needs_adt = pytest.mark.skipif(not ADT_VRS.is_file(), reason="../shared/data/adt_sample not present")


@pytest.fixture(scope="module")
def aria_sensor_size(tmp_path_factory) -> Path:
    """An Aria render with the calibrated sensor model stored at the 640x480 sensor size (noise
    drawn per stored pixel = per sensor pixel): 2 sequences x 6 frames, 24 images."""
    out = tmp_path_factory.mktemp("realism") / "aria640"
    render_dataset(
        RenderConfig(
            out=out,
            rig="aria",
            sequences=2,
            frames_per_sequence=6,
            output_size=(640, 480),
            sensor_model="aria-slam",
            progress=False,
        )
    )
    return out


@needs_adt
def test_vrs_reader_on_the_adt_sample():
    target = {c.label: c.camera for c in load_rig("aria").rescaled((160, 120)).cameras}
    src = vrs_source(ADT_VRS, target, max_frames=10)
    assert src.kind == "vrs" and [c.label for c in src.cameras] == ["camera-slam-left", "camera-slam-right"]
    for cam in src.cameras:
        assert len(cam.images) == 3 and all(i.shape == (120, 160) and i.dtype == np.uint8 for i in cam.images)
        assert cam.geometry.size == (160, 120) and cam.geometry.valid.mean() > 0.7
        means = [frame_stats(i, cam.geometry).values["mean"] for i in cam.images]
        assert all(60 < m < 85 for m in means)  # the recording's auto-exposure holds about 71 DN
    # a folder holding video.vrs is the same source; max_frames spreads the frames
    assert real_source(ADT_VRS.parent, target, 2).count == 4


@needs_adt
def test_calibrated_render_covers_the_adt_noise(aria_sensor_size, tmp_path):
    out = tmp_path / "r"
    res = CliRunner().invoke(main, ["realism", str(aria_sensor_size), "--real", str(ADT_VRS), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "noise (robust Laplacian) (DN)" in res.output and "covered" in res.output
    data = json.loads((out / "realism.json").read_text())
    assert data["format"] == "simxr-realism" and data["synthetic"]["images"] == 24
    (comparison,) = data["comparisons"]
    assert comparison["images"] == 6
    rows = {r["key"]: r for r in comparison["rows"]}
    assert rows["noise"]["verdict"] == "covered", rows["noise"]
    assert 0.9 < rows["noise"]["real_p5_p50_p95"][1] < 1.2  # ADT's sensor noise at 640x480: about 1 DN
    for key in ("mean", "contrast", "saturated", "black", "vignetting"):
        assert rows[key]["verdict"] == "covered", rows[key]
    assert (out / "realism.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    section = realism_section([out / "realism.json"])
    assert "## Synthetic against real" in section.markdown and "| noise (robust Laplacian) (DN) |" in section.markdown
    assert f"{rows['noise']['real_p5_p50_p95'][1]:.2f}" in section.markdown and "covered" in section.html
    assert section.images["realism.png"] == (out / "realism.png").read_bytes()


def _error(args) -> str:
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2, res.output
    lines = [x for x in res.output.splitlines() if x.startswith("error:")]
    assert len(lines) == 1, res.output
    return lines[0]


def test_bad_sources_are_one_line_errors(aria_sensor_size, tmp_path):
    out = ["--out", str(tmp_path / "r")]
    junk = tmp_path / "junk.vrs"
    junk.write_text("not a recording")
    assert "junk.vrs: projectaria_tools cannot open this VRS file" in _error(
        ["realism", str(aria_sensor_size), "--real", str(junk), *out]
    )
    pngs = tmp_path / "pngs"
    pngs.mkdir()
    cv2.imwrite(str(pngs / "camera-slam-left_0.png"), np.full((100, 100), 90, np.uint8))
    line = _error(["realism", str(aria_sensor_size), "--real", str(pngs), *out])
    assert "camera-slam-left_0.png: wrong size: 100x100" in line and "640x480" in line
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "holds no .png file" in _error(["realism", str(aria_sensor_size), "--real", str(empty), *out])
    assert "not a dataset" in _error(["realism", str(tmp_path), "--real", str(empty), *out])
    assert not (tmp_path / "r").exists()  # nothing written on bad input
    # a PNG of the right size is read (area-averaged 2x from 1280x960 would be too)
    good = tmp_path / "good"
    good.mkdir()
    cv2.imwrite(str(good / "a.png"), np.full((480, 640), 90, np.uint8))
    assert real_source(good, stored_cameras(Dataset(aria_sensor_size)), 10).count == 1


ADT_DEPTH = SHARED / "data" / "adt_sample" / "depth_images.vrs"


@pytest.mark.skipif(not ADT_DEPTH.is_file(), reason="../shared/data/adt_sample not present")
def test_a_vrs_without_slam_streams(aria_sensor_size, tmp_path):
    line = _error(["realism", str(aria_sensor_size), "--real", str(ADT_DEPTH), "--out", str(tmp_path / "r")])
    assert "depth_images.vrs: no SLAM image stream for camera-slam-left" in line


@needs_adt
def test_adt_shards_are_the_vrs_frames(tmp_path):
    """ADT shards (upright, 120x160) read as a source give the statistics of the same frames
    read from the VRS file (sideways, 640x480 area-averaged): the orientation does not matter."""
    shards = tmp_path / "adt"
    write_adt_shards(AdtShardConfig(ADT_VRS.parent, shards, min_frames=2, max_frames=3, workers=1, progress=False))
    target = {c.label: c.camera for c in load_rig("aria").rescaled((160, 120)).cameras}
    from_shards = real_source(shards, target, 10)
    from_vrs = vrs_source(ADT_VRS, target, 10)
    assert from_shards.kind == "adt" and from_shards.cameras[0].images[0].shape == (160, 120)
    n = len(from_shards.cameras[0].images)
    assert n >= 2
    for a, b in zip(from_shards.cameras, from_vrs.cameras):
        assert a.label == b.label
        for x, y in zip(a.images, b.images[:n]):
            sx, sy = frame_stats(x, a.geometry).values, frame_stats(y, b.geometry).values
            assert sx["mean"] == pytest.approx(sy["mean"], abs=0.5)
            assert sx["noise"] == pytest.approx(sy["noise"], rel=0.05)


@needs_adt
def test_the_per_pixel_room_has_the_fine_detail_of_real_frames(tmp_path):
    """The room ray cast at every stored pixel (the default) against once per 2x2 block, the
    same seed, so the same draws: at 160x120 its spectrum falls less steeply and its strongest
    gradients are larger (the detail the 2x2 upsampling loses), and the real ADT frames'
    median spectrum slope lies inside its range."""
    stats = {}
    for block in (1, 2):
        out = tmp_path / f"block{block}"
        cfg = RenderConfig(out=out, rig="aria", sequences=4, frames_per_sequence=4, room_block=block)
        render_dataset(replace(cfg, sensor_model="aria-slam", progress=False))
        report = measure(out, [ADT_VRS], max_frames=16)
        (comparison,) = report.comparisons
        stats[block] = report.synthetic.values, {r.key: r for r in comparison.rows}
    fine, coarse = stats[1][0], stats[2][0]
    assert np.nanmedian(fine["spectrum_slope"]) < np.nanmedian(coarse["spectrum_slope"]) - 0.2
    assert np.nanpercentile(fine["gradient_p90"], 90) > np.nanpercentile(coarse["gradient_p90"], 90)
    real_beta = stats[1][1]["spectrum_slope"].real[1]
    assert np.nanpercentile(fine["spectrum_slope"], 5) < real_beta < np.nanpercentile(fine["spectrum_slope"], 95)
