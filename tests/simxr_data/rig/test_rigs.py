"""The rig package: the shipped rigs, the Aria importer (both readers), validation errors,
the vignetting profile and the CLI."""

from __future__ import annotations

import copy
import fnmatch
import hashlib
import importlib.util
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from simxr_data.cameras.fov import valid_pixels_and_rays
from simxr_data.cli.rig_cmds import rig_group
from simxr_data.errors import InputError
from simxr_data.rig import (
    dump_rig,
    invert,
    load_rig,
    make_transform,
    rig_from_dict,
    rig_to_dict,
    save_rig,
    shipped_rig_names,
    shipped_rig_path,
    upright_rig,
)
from simxr_data.rig import model as rig_model
from simxr_data.rig.aria import CAD_T_SLAMLEFT_CPF, rig_from_aria_calibration

ROOT = Path(__file__).resolve().parents[3]
REFERENCE = ROOT.parent / "shared" / "reference"
ARIA_JSON = REFERENCE / "aria_gen1_factory_calibration_1WM103600M1292.json"
UMETRACK_JSON = REFERENCE / "quest_like_headset_umetrack.json"
MPS_SAMPLE = ROOT.parent / "shared" / "data" / "aria_mps_sample"
VIGNETTING_PNG = MPS_SAMPLE / "slam_vignetting_full_reso_mask.png"
needs_reference = pytest.mark.skipif(not ARIA_JSON.exists(), reason="../shared/reference missing")
needs_mps_sample = pytest.mark.skipif(not VIGNETTING_PNG.exists(), reason="../shared/data/aria_mps_sample missing")
SLAM = ("camera-slam-left", "camera-slam-right")
SHIPPED_RIGS = shipped_rig_names()


@pytest.fixture(scope="module")
def rigs():
    return {name: load_rig(name) for name in SHIPPED_RIGS}


@pytest.fixture(scope="module")
def pa_device():
    calibration = pytest.importorskip("projectaria_tools.core.calibration")
    return calibration.device_calibration_from_json_string(ARIA_JSON.read_text())


def transform_points(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ T[:3, :3].T + T[:3, 3]


# ------------------------------------------------------------------ shipped rigs
#: sha256 of each rig's file form (rig_to_dict, as sorted JSON) from before the rig became a
#: package: the rendered datasets' configuration hashes are made of it, so these must not move
FILE_FORM_SHA256 = {
    "quest2": "6563eb212b2fadfbe695a1c8f54f67d639c7306ab8a92080469010b7e4c42e4f",
    "unrealego": "d965354d681399fe8648e1af86fdd3b29f8a1f3a0d662ec66bcbe167a5a227fb",
}


def test_shipped_rigs_are_camera_rigs_at_the_top_in_one_copy():
    folder = ROOT / "camera_rigs"
    assert not (ROOT / "simxr_data" / "rig" / "data").exists() and not (ROOT / "simxr_data" / "rigs_data").exists()
    assert set(SHIPPED_RIGS) >= {"quest2", "aria", "unrealego"}
    assert SHIPPED_RIGS == tuple(sorted(p.stem for p in folder.glob("*.yaml")))
    for name in SHIPPED_RIGS:
        assert shipped_rig_path(name).resolve() == (folder / f"{name}.yaml").resolve()
        assert load_rig(name).name == name
    tomllib = pytest.importorskip("tomllib")
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "camera_rigs" in setuptools["packages"]["find"]["include"]
    for f in folder.iterdir():  # pip install . ships every file of camera_rigs/ (the wheel test checks it)
        if f.name != "__init__.py" and f.name != "__pycache__":
            assert any(fnmatch.fnmatch(f.name, p) for p in setuptools["package-data"]["camera_rigs"]), f.name


def test_a_rig_file_added_to_the_folder_is_found_by_its_name(tmp_path, monkeypatch):
    """--rig NAME takes any NAME.yaml of the rigs' folder; no list of names is kept in code."""
    package = tmp_path / "my_rigs"
    shutil.copytree(ROOT / "camera_rigs", package)
    d = yaml.safe_load((package / "quest2.yaml").read_text())
    d["name"] = "my-headset"
    (package / "my-headset.yaml").write_text(yaml.safe_dump(d))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(rig_model, "RIGS_PACKAGE", "my_rigs")
    assert "my-headset" in shipped_rig_names()
    assert load_rig("my-headset").name == "my-headset" and load_rig("aria").name == "aria"
    listed = CliRunner().invoke(rig_group, ["list"])
    assert listed.exit_code == 0 and f"rigs folder: {package}" in listed.output
    assert "my-headset: 4 cameras (cam0, cam1, cam2, cam3)" in listed.output
    with pytest.raises(InputError, match=r"not a shipped rig \(aria, my-headset, quest2, unrealego\)"):
        load_rig("quest3")
    with pytest.raises(InputError, match="no shipped rig of that name"):
        shipped_rig_path("../my_rigs/quest2")
    monkeypatch.setattr(rig_model, "RIGS_PACKAGE", "no_such_rigs_package")
    with pytest.raises(InputError, match="the shipped rigs are not installed: reinstall"):
        load_rig("quest2")


@pytest.mark.parametrize("name", sorted(FILE_FORM_SHA256))
def test_rigs_without_a_measured_profile_keep_their_file_form(rigs, name):
    form = rig_to_dict(rigs[name])
    assert "vignetting" not in form and rigs[name].vignetting(rigs[name].labels[0], (160, 120)) is None
    assert hashlib.sha256(json.dumps(form, sort_keys=True).encode()).hexdigest() == FILE_FORM_SHA256[name]


@pytest.mark.parametrize("name", SHIPPED_RIGS)
def test_round_trip_over_the_valid_fov_of_every_shipped_camera(rigs, name):
    """unproject(project(x)) within 1e-3 px over every camera's valid FOV (float64),
    at the native size and at the output size."""
    for rig in (rigs[name], rigs[name].rescaled(rigs[name].render.output_size)):
        for c in rig.cameras:
            cam = c.camera
            u, v = np.meshgrid(np.linspace(-0.5, cam.width - 0.5, 161), np.linspace(-0.5, cam.height - 0.5, 121))
            pixels = np.stack((u, v), -1).reshape(-1, 2)
            rays, ok = valid_pixels_and_rays(cam, pixels)
            assert ok.mean() > 0.6, (name, c.label)
            err = np.linalg.norm(cam.project(rays[ok]) - pixels[ok], axis=-1)
            assert err.max() < 1e-3, (name, c.label, err.max())
            rays = np.random.default_rng(0).normal(size=(20000, 3))
            seen = rays[cam.valid(rays)]
            back = cam.unproject(cam.project(seen))
            unit = seen / np.linalg.norm(seen, axis=-1, keepdims=True)
            assert np.abs(back - unit).max() < 1e-9


def test_mount_puts_a_level_headset_at_the_eyes(rigs):
    for rig in rigs.values():
        R, t = rig.T_head_headset[:3, :3], rig.T_head_headset[:3, 3]
        # headset x left, y up, z forward = head +y, +z, +x
        np.testing.assert_allclose(R, [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-12)
        assert 0.05 < t[0] < 0.25 and abs(t[1]) < 1e-9 and 0.0 < t[2] < 0.15
        for label in rig.labels:  # every camera sits in front of the Head joint
            assert rig.T_head_camera(label)[0, 3] > 0.05


def test_render_defaults(rigs):
    for rig in rigs.values():
        assert rig.render.size == (640, 480) and rig.render.output_size == (160, 120)
        assert rig.render.monochrome
        assert all(c.camera.size == (640, 480) for c in rig.cameras)


@needs_reference
def test_aria_rig_has_the_exact_factory_calibration(rigs, pa_device):
    rig = rigs["aria"]
    factory = {c["Label"]: c for c in json.loads(ARIA_JSON.read_text())["CameraCalibrations"]}
    assert rig.labels == SLAM
    for c in rig.cameras:
        assert c.camera.name == "fisheye624"
        assert list(c.camera.params) == factory[c.label]["Projection"]["Params"]  # bit-exact
        assert (c.camera.max_ray_angle, c.camera.valid_radius) == (1.4, 330.0)
        T_cpf_camera = pa_device.get_transform_cpf_sensor(c.label).to_matrix()
        np.testing.assert_allclose(c.T_headset_camera, T_cpf_camera, atol=1e-12)
    left, right = rig.cameras
    assert np.linalg.norm(left.position - right.position) == pytest.approx(0.142, abs=1e-3)
    for c, side in ((left, 1), (right, -1)):
        axis = c.optical_axis  # CPF: x left, y up, z forward
        assert side * math.degrees(math.atan2(axis[0], axis[2])) == pytest.approx(38, abs=1.5)
        assert math.degrees(math.asin(axis[1])) == pytest.approx(-3, abs=1)
        assert c.T_headset_camera[:3, 0] @ [0, -1, 0] > 0.99  # image +x points down


@needs_reference
def test_quest2_rig_is_the_umetrack_headset_at_640x480(rigs):
    rig = rigs["quest2"]
    ume = json.loads(UMETRACK_JSON.read_text())
    assert "stand-in" in rig.description and "NOT an official Quest 2" in rig.description
    assert "cx = UmeTrack cx + 2 px" in rig.source
    assert len(rig.cameras) == 4
    for c, i, e in zip(rig.cameras, ume["intrinsics"], ume["extrinsics_headset_camera"]):
        assert c.camera.name == "fisheye62" and c.camera.size == (640, 480)
        keys = ("fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4", "k5", "k6", "p1", "p2")
        want = [i[k] + (2.0 if k == "cx" else 0.0) for k in keys]
        np.testing.assert_allclose(c.camera.params, want, rtol=0, atol=1e-12)
        # the json's matrices are orthonormal to ~1e-7 only (float32 source data)
        np.testing.assert_allclose(c.T_headset_camera[:3, :3], e["R_headset_camera"], atol=1e-6)
        np.testing.assert_allclose(c.position, e["t_headset_camera_m"], atol=1e-12)
    up = [c.optical_axis[1] for c in rig.cameras]
    assert up[0] > 0.3 and up[3] > 0.3 and up[1] < -0.5 and up[2] < -0.5  # 2 up, 2 down
    assert rig.cameras[0].position[0] > 0 > rig.cameras[3].position[0]  # cam0 left, cam3 right


def test_unrealego_rig_looks_down_from_a_boom(rigs):
    rig = rigs["unrealego"]
    assert len(rig.cameras) == 2 and {c.camera.name for c in rig.cameras} == {"kb4"}
    for c in rig.cameras:
        assert c.optical_axis[1] < -math.sin(math.radians(45))  # mostly downward
        assert c.position[2] > 0.05 and c.position[1] > 0.0  # in front of and above the eyes
    assert np.linalg.norm(rig.cameras[0].position - rig.cameras[1].position) > 0.08


def test_save_and_load_round_trip(rigs, tmp_path):
    for rig in rigs.values():
        path = save_rig(rig, tmp_path / f"{rig.name}.yaml")
        back = load_rig(path)
        assert (back.name, back.labels, back.render) == (rig.name, rig.labels, rig.render)
        assert (back.description, back.source) == (rig.description, rig.source)
        assert back.vignetting_profile == rig.vignetting_profile  # a shipped profile is found from anywhere
        for a, b in zip(rig.cameras, back.cameras):
            assert a.camera == b.camera  # parameters bit-exact
            np.testing.assert_allclose(a.T_headset_camera, b.T_headset_camera, atol=1e-15)
        again = load_rig(save_rig(back, tmp_path / "again.yaml"))
        assert dump_rig(again).startswith("# SimXR camera rig")
        for a, b in zip(rig.cameras, again.cameras):
            np.testing.assert_allclose(a.T_headset_camera, b.T_headset_camera, atol=1e-15)


# ------------------------------------------------------------------ Aria import
@needs_reference
def test_imported_aria_calibration_reproduces_projectaria(pa_device, tmp_path):
    rig = rig_from_aria_calibration(ARIA_JSON, cameras=(*SLAM, "camera-rgb"))
    assert rig.name == "aria-1WM103600M1292"
    T_device_cpf = pa_device.get_transform_device_cpf().to_matrix()
    points = np.random.default_rng(1).normal(size=(2000, 3)) * [1.0, 1.0, 1.0] + [0, 0, 1.5]
    for c in rig.cameras:
        pa = pa_device.get_camera_calib(c.label)
        T_camera_cpf = np.linalg.inv(pa.get_transform_device_camera().to_matrix()) @ T_device_cpf
        p_pa = transform_points(T_camera_cpf, points)
        p_ours = transform_points(invert(c.T_headset_camera), points)
        ok = c.camera.valid(p_ours)
        assert ok.sum() > 300
        want = np.array([pa.project_no_checks(p) for p in p_pa[ok]])
        assert np.abs(c.camera.project(p_ours[ok]) - want).max() < 1e-6
        assert np.array_equal(ok, [pa.project(p) is not None for p in p_pa])
    shipped = load_rig("aria")
    imported = load_rig(save_rig(rig_from_aria_calibration(ARIA_JSON), tmp_path / "a.yaml"))
    for a, b in zip(shipped.cameras, imported.cameras):
        assert a.camera == b.camera
        np.testing.assert_allclose(a.T_headset_camera, b.T_headset_camera, atol=1e-15)


@needs_reference
def test_cad_cpf_table_matches_projectaria():
    calibration = pytest.importorskip("projectaria_tools.core.calibration")
    doc = json.loads(ARIA_JSON.read_text())
    for subtype, (t, q) in CAD_T_SLAMLEFT_CPF.items():
        doc["DeviceClassInfo"]["BuildVersion"] = subtype
        pa = calibration.device_calibration_from_json_string(json.dumps(doc))
        want = pa.get_transform_device_cpf().to_matrix()
        np.testing.assert_allclose(make_transform(t, q), want, atol=1e-14)


def online_record(old_format: bool = False) -> dict:
    """An MPS online-calibration record made from the factory cameras."""
    doc = json.loads(ARIA_JSON.read_text())
    cams = []
    for c in doc["CameraCalibrations"]:
        c = dict(c)
        if c["Label"] in SLAM:
            c["ConfigData"] = {
                "ImageWidth": 640,
                "ImageHeight": 480,
                "MaxSolidAngle": 1.4,
                "ValidRadius": 330.0,
            }
        cams.append(c)
    if old_format:
        return {
            "tracking_timestamp_us": "1000",
            "utc_timestamp_ns": "2000",
            "CameraCalibrations": str(cams),
            "ImuCalibrations": str(doc["ImuCalibrations"]),
        }
    return {
        "tracking_timestamp_us": 1000,
        "utc_timestamp_ns": 2000,
        "CameraCalibrations": cams,
        "ImuCalibrations": doc["ImuCalibrations"],
    }


@needs_reference
@pytest.mark.parametrize("old_format", [False, True])
def test_online_calibration_jsonl_imports(tmp_path, old_format):
    path = tmp_path / "online_calibration.jsonl"
    record = online_record(old_format)
    path.write_text(json.dumps(record) + "\n" + json.dumps(record) + "\n")
    factory = load_rig("aria")
    rig = rig_from_aria_calibration(path, subtype="DVT-L", record=1)
    for a, b in zip(factory.cameras, rig.cameras):
        assert a.camera == b.camera
        np.testing.assert_allclose(a.T_headset_camera, b.T_headset_camera, atol=1e-14)
    assumed = rig_from_aria_calibration(path)  # no subtype in online files: DVT-S assumed
    assert "DVT-S (subtype assumed)" in assumed.source
    shift = assumed.cameras[0].position - factory.cameras[0].position
    assert 1e-3 < np.linalg.norm(shift) < 5e-3
    if not old_format:  # projectaria reads the same file to the same cameras
        mps = pytest.importorskip("projectaria_tools.core.mps")
        pa = mps.read_online_calibration(str(path))[1].get_camera_calib("camera-slam-right")
        assert list(pa.get_projection_params()) == list(rig.cameras[1].camera.params)


@needs_reference
def test_aria_import_errors(tmp_path):
    with pytest.raises(InputError, match="camera 'camera-nope': not in the file"):
        rig_from_aria_calibration(ARIA_JSON, cameras=("camera-nope",))
    bad = json.loads(ARIA_JSON.read_text())
    bad["CameraCalibrations"][1]["Projection"]["Params"] = [1.0] * 14
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    with pytest.raises(InputError) as err:
        rig_from_aria_calibration(path)
    msg = str(err.value)
    assert "bad.json" in msg and "camera-slam-right" in msg and "Projection.Params" in msg
    path.write_text("{not json")
    with pytest.raises(InputError, match="neither JSON nor JSON lines"):
        rig_from_aria_calibration(path)


def _same_rig(a, b, atol: float = 1e-9) -> float:
    """Assert two rigs equal (camera models exactly, poses to ``atol``); the largest pose difference."""
    assert (a.name, a.labels, a.render, a.description, a.source) == (
        b.name,
        b.labels,
        b.render,
        b.description,
        b.source,
    )
    np.testing.assert_array_equal(a.T_head_headset, b.T_head_headset)
    worst = 0.0
    for x, y in zip(a.cameras, b.cameras):
        assert x.camera == y.camera, x.label  # model, parameters, size, limits: bit-exact
        worst = max(worst, float(np.abs(x.T_headset_camera - y.T_headset_camera).max()))
    assert worst <= atol
    return worst


@needs_reference
@pytest.mark.parametrize("cameras", [SLAM, (*SLAM, "camera-rgb")])
@pytest.mark.parametrize("subtype", [None, "DVT-S"])
def test_projectaria_and_own_readers_give_the_same_rig(cameras, subtype):
    """projectaria_tools' device calibration reader and the own reader (with its CAD table)
    agree on the real factory calibration: parameters bit-exact, poses to 3e-16 (measured)."""
    pytest.importorskip("projectaria_tools.core.calibration")
    pa = rig_from_aria_calibration(ARIA_JSON, cameras=cameras, subtype=subtype, parser="projectaria")
    own = rig_from_aria_calibration(ARIA_JSON, cameras=cameras, subtype=subtype, parser="own")
    assert _same_rig(pa, own, atol=1e-14) > 0.0  # two computations, not one
    _same_rig(rig_from_aria_calibration(ARIA_JSON, cameras=cameras, subtype=subtype), pa, atol=0.0)  # auto


@needs_mps_sample
def test_both_readers_agree_on_a_real_online_calibration(tmp_path):
    """The MPS sample's online calibration (no DeviceClassInfo, no OriginSpecification): both
    readers give the same rig; an ImageSizes field (MPS 1.1 on) resizes both alike."""
    pytest.importorskip("projectaria_tools.core.calibration")
    path = MPS_SAMPLE / "trajectory" / "online_calibration.jsonl"
    for record in (0, 60):
        pa = rig_from_aria_calibration(path, record=record, parser="projectaria")
        _same_rig(pa, rig_from_aria_calibration(path, record=record, parser="own"), atol=1e-14)
    doc = json.loads(path.read_text().splitlines()[0])
    doc["ImageSizes"] = [[640, 480], [640, 480], [1408, 1408]]
    sized = tmp_path / "online_1_1.json"
    sized.write_text(json.dumps(doc))
    three = (*SLAM, "camera-rgb")
    pa = rig_from_aria_calibration(sized, cameras=three, parser="projectaria")
    _same_rig(pa, rig_from_aria_calibration(sized, cameras=three, parser="own"), atol=1e-14)
    rgb = pa.camera("camera-rgb").camera
    assert rgb.size == (1408, 1408) and rgb.valid_radius == pytest.approx(1415.0 * 1408 / 2880)


def test_reader_choice_is_checked():
    with pytest.raises(InputError, match="parser 'nope'"):
        rig_from_aria_calibration(ARIA_JSON, parser="nope")


# ------------------------------------------------------------------ vignetting
def _derivation_script():
    spec = importlib.util.spec_from_file_location(
        "derive_aria_vignetting", ROOT / "scripts" / "derive_aria_vignetting.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_aria_rig_has_the_measured_vignetting_profile(rigs):
    rig = rigs["aria"]
    profile = rig.vignetting_profile
    assert rig_to_dict(rig)["vignetting"] == "aria_slam_vignetting.json" and "projectaria_tools" in profile.source
    assert len(profile.radius) == 64 and profile.radius[0] == 0.0 and profile.radius[-1] == pytest.approx(0.8)
    assert np.all(np.diff(profile.gain) <= 1e-3)  # falls off (to the image's quantisation)
    assert profile.gain[0] > 0.99 and 0.5 < profile.gain[-1] < 0.55
    for label in rig.labels:
        for size in ((640, 480), (160, 120)):
            g = rig.vignetting(label, size)
            assert g.shape == size[::-1] and g.dtype == np.float32
            assert 0.5 < g.min() and g.max() <= 1.0
            cx, cy = rig.camera(label).rescaled(size).camera.principal_point  # the profile's centre
            assert g[round(cy), round(cx)] == pytest.approx(profile.gain[0], abs=2e-3)
            assert g.max() <= max(profile.gain) + 1e-6
        # the output-size image is the full-size one averaged over 4x4 blocks, nearly
        full, small = rig.vignetting(label, (640, 480)), rig.vignetting(label, (160, 120))
        assert np.abs(full.reshape(120, 4, 160, 4).mean(axis=(1, 3)) - small).max() < 3e-3
    with pytest.raises(KeyError):
        rig.vignetting("camera-rgb", (640, 480))


def test_vignetting_turns_with_the_upright_images(rigs):
    upright, turns = upright_rig(rigs["aria"])
    for label, k in turns.items():
        before, after = rigs["aria"].vignetting(label, (640, 480)), upright.vignetting(label, (480, 640))
        np.testing.assert_allclose(after, np.rot90(before, -k), atol=1e-6)  # clockwise quarter turns


@needs_mps_sample
def test_profile_describes_the_measured_image(rigs):
    """Within the measured circle the rig's gain images are the measured mask to 1 % on average
    (the mask is one image for both cameras; the profile sits on each camera's principal point)."""
    import cv2

    measured = cv2.imread(str(VIGNETTING_PNG), cv2.IMREAD_UNCHANGED).astype(np.float64) / 255.0
    rig = rigs["aria"]
    for label in rig.labels:
        g = rig.vignetting(label, (640, 480))
        cx, cy = rig.camera(label).camera.principal_point
        v, u = np.mgrid[:480, :640]
        inside = (measured > 0) & (np.hypot(u - cx, v - cy) <= 0.8 * 400)
        err = np.abs(g - measured)[inside]
        assert err.mean() < 0.01 and err.max() < 0.06, (label, err.mean(), err.max())


@needs_mps_sample
def test_derivation_script_reproduces_the_shipped_profile():
    profile = _derivation_script().derive(VIGNETTING_PNG)
    shipped = json.loads((ROOT / "camera_rigs" / "aria_slam_vignetting.json").read_text())
    assert profile["radius"] == shipped["radius"] and profile["source"] == shipped["source"]
    np.testing.assert_allclose(profile["gain"], shipped["gain"], atol=1e-5)


def test_vignetting_key_errors_and_own_profiles(tmp_path):
    d = _aria_dict()
    d["vignetting"] = "nope.json"
    with pytest.raises(InputError, match=r"x.yaml: field 'vignetting': no profile 'nope.json'"):
        rig_from_dict(d, tmp_path / "x.yaml")
    d["vignetting"] = 5
    with pytest.raises(InputError, match="field 'vignetting': must be the name or path"):
        rig_from_dict(d, tmp_path / "x.yaml")
    mine = {"radius": [0.0, 0.5, 1.0], "gain": [1.0, 0.9, 0.4], "source": "made up"}
    (tmp_path / "mine.json").write_text(json.dumps(mine))
    d["vignetting"] = "mine.json"  # beside the rig file
    rig = rig_from_dict(d, tmp_path / "x.yaml")
    g = rig.vignetting("camera-slam-left", (640, 480))
    assert g[0, 0] == pytest.approx(
        np.interp(math.hypot(*rig.camera("camera-slam-left").camera.principal_point) / 400, [0, 0.5, 1], [1, 0.9, 0.4]),
        abs=1e-6,
    )
    for bad, field, problem in (
        ({"radius": [0.0, 0.5], "gain": [1.0, 1.2]}, "gain", "must lie in [0, 1]"),
        ({"radius": [0.1, 0.5], "gain": [1.0, 0.9]}, "radius", "must start at 0 and increase"),
        ({"radius": [0.0, 0.5], "gain": [1.0]}, "gain", "1 values for 2 radii"),
        ({"radius": [0.0, 0.5], "gain": [1.0, 0.9], "gamma": 2}, "gamma", "unknown field"),
    ):
        (tmp_path / "mine.json").write_text(json.dumps(bad))
        with pytest.raises(InputError) as err:
            rig_from_dict(d, tmp_path / "x.yaml")
        assert str(err.value).startswith(f"{tmp_path / 'mine.json'}: field '{field}': ") and problem in str(err.value)


# ------------------------------------------------------------------ bad rig files
def _aria_dict() -> dict:
    return yaml.safe_load(shipped_rig_path("aria").read_text())


def _cam(d: dict) -> dict:
    return d["cameras"][1]


def _look_up(d: dict) -> None:  # optical axis along the headset's +y (up)
    _cam(d)["T_headset_camera"]["quaternion_xyzw"] = [-math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)]


BAD_EDITS = {
    "unknown model": (
        lambda d: _cam(d).update(model="fisheye999"),
        "model",
        "unknown camera model",
    ),
    "parameter count": (lambda d: _cam(d)["params"].pop(), "params", "got 14 values"),
    "non-unit quaternion": (
        lambda d: _cam(d)["T_headset_camera"].update(quaternion_xyzw=[0.1, 0.2, 0.3, 0.4]),
        "T_headset_camera.quaternion_xyzw",
        "not a unit quaternion",
    ),
    "missing field": (lambda d: _cam(d).pop("image_size"), "image_size", "missing"),
    "looking away": (_look_up, "T_headset_camera", "nowhere near the body"),
    "misspelt field": (lambda d: _cam(d).update(valid_radius=3), "valid_radius", "unknown field"),
    "bad radius": (lambda d: _cam(d).update(valid_radius_px=-1), "valid_radius_px", "positive"),
    "principal point outside the image": (
        lambda d: _cam(d)["params"].__setitem__(1, 5000.0),
        "params",
        "principal point (5000.0, ",
    ),  # Fisheye624: f, cx, cy, ...
}


@pytest.mark.parametrize("case", list(BAD_EDITS))
def test_bad_rig_is_one_line_naming_file_camera_and_field(tmp_path, case):
    edit, field, problem = BAD_EDITS[case]
    d = copy.deepcopy(_aria_dict())
    edit(d)
    path = tmp_path / "bad_rig.yaml"
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(InputError) as err:
        load_rig(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: camera 'camera-slam-right': field '{field}': "), msg
    assert problem in msg
    result = CliRunner().invoke(rig_group, ["check", str(path)])
    assert result.exit_code == 2
    assert f"error: {msg}" in result.output


def test_bad_rig_level_fields(tmp_path):
    d = _aria_dict()
    del d["T_head_headset"]
    with pytest.raises(InputError, match=r"x.yaml: field 'T_head_headset': missing$"):
        rig_from_dict(d, "x.yaml")
    d = _aria_dict()
    d["render"]["output_size"] = [160, 100]
    with pytest.raises(InputError, match="render.output_size"):
        rig_from_dict(d, "x.yaml")
    path = tmp_path / "broken.yaml"
    path.write_text("name: [unclosed\n")
    with pytest.raises(InputError, match="broken.yaml: not valid YAML"):
        load_rig(path)
    with pytest.raises(InputError, match="not a shipped rig"):
        load_rig("quest3")


# ------------------------------------------------------------------ CLI
def test_cli_show_check_and_import(tmp_path):
    runner = CliRunner()
    png = tmp_path / "aria.png"
    result = runner.invoke(rig_group, ["show", "aria", "--png", str(png)])
    assert result.exit_code == 0, result.output
    assert "FOV h x v" in result.output and "151.2 x112.3" in result.output
    assert "baseline 0.1420 m, optical axes 76.1 deg apart" in result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    result = runner.invoke(rig_group, ["check", "quest2"])
    assert result.exit_code == 0 and "ok: quest2: 4 cameras" in result.output
    if ARIA_JSON.exists():
        out = tmp_path / "mine.yaml"
        result = runner.invoke(rig_group, ["import-aria", str(ARIA_JSON), "--out", str(out)])
        assert result.exit_code == 0, result.output
        assert load_rig(out).labels == SLAM
        result = runner.invoke(rig_group, ["check", str(out)])
        assert result.exit_code == 0
        own = tmp_path / "own.yaml"
        result = runner.invoke(rig_group, ["import-aria", str(ARIA_JSON), "--out", str(own), "--parser", "own"])
        assert result.exit_code == 0, result.output
        _same_rig(load_rig(own), load_rig(out), atol=1e-14)
        result = runner.invoke(rig_group, ["import-aria", str(ARIA_JSON), "--out", str(out), "--camera", "camera-xyz"])
        assert result.exit_code == 2 and "error:" in result.output


def test_upright_rig_turns_aria_once_and_keeps_geometry():
    """Aria's SLAM images are sideways (+u points down): one clockwise turn makes +v point
    down; the turned cameras see every point where the originals do."""
    rig = load_rig("aria")
    upright, turns = upright_rig(rig)
    assert turns == {"camera-slam-left": 1, "camera-slam-right": 1}
    for before, after in zip(rig.cameras, upright.cameras):
        assert after.camera.size == (480, 640)
        assert after.T_headset_camera[1, 1] < -0.5  # image +v along headset -y (down)
        assert np.allclose(after.T_headset_camera[:3, 3], before.T_headset_camera[:3, 3])
        p_headset = np.array([[0.1, -0.3, 0.4], [-0.2, -0.5, 0.3]])

        def pix(c, p_headset=p_headset):
            T = np.linalg.inv(c.T_headset_camera)
            return c.camera.project(p_headset @ T[:3, :3].T + T[:3, 3])

        assert np.allclose(pix(after), turn_pixels_cw(pix(before), before.camera.size), atol=1e-9)


def turn_pixels_cw(uv, size):
    from simxr_data.cameras.rotate import turn_pixels

    return turn_pixels(uv, size, 1)


def test_rig_upright_command_writes_a_portrait_aria_rig(tmp_path):
    from click.testing import CliRunner

    from simxr_data.cli import main as cli

    out = tmp_path / "aria_upright.yaml"
    result = CliRunner().invoke(cli, ["rig", "upright", "aria", "--out", str(out)])
    assert result.exit_code == 0, result.output
    rig = load_rig(out)
    assert rig.name == "aria-upright" and rig.render.size == (480, 640) and rig.render.output_size == (120, 160)
    assert all(c.camera.size == (480, 640) for c in rig.cameras)
