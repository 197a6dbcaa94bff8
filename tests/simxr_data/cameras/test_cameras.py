"""Camera models against their references: OpenCV (KB4), projectaria_tools (Fisheye624),
UmeTrack's FishEye62 formula, and themselves (round trips, numpy = torch, gradients)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from simxr_data.cameras import (
    KB4,
    MODELS,
    CameraParameterError,
    Fisheye62,
    Fisheye624,
    Pinhole,
    make_camera,
)

REFERENCE = Path(__file__).resolve().parents[3].parent / "shared" / "reference"
ARIA_JSON = REFERENCE / "aria_gen1_factory_calibration_1WM103600M1292.json"
UMETRACK_JSON = REFERENCE / "quest_like_headset_umetrack.json"
needs_reference = pytest.mark.skipif(not ARIA_JSON.exists(), reason="../shared/reference missing")


def random_rays(n: int, max_angle: float, seed: int = 0, depth: bool = True) -> np.ndarray:
    """Rays uniform in solid angle within ``max_angle`` of +z, at random depths 0.1-10 m."""
    rng = np.random.default_rng(seed)
    cos = rng.uniform(math.cos(max_angle), 1.0, n)
    sin, phi = np.sqrt(1 - cos**2), rng.uniform(0, 2 * np.pi, n)
    rays = np.stack((sin * np.cos(phi), sin * np.sin(phi), cos), -1)
    return rays * rng.uniform(0.1, 10.0, (n, 1)) if depth else rays


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.fixture(scope="module")
def aria_device():
    calibration = pytest.importorskip("projectaria_tools.core.calibration")
    return calibration.device_calibration_from_json_string(ARIA_JSON.read_text())


def aria_model(pa_cam) -> Fisheye624:
    return Fisheye624(
        tuple(pa_cam.get_projection_params()),
        *pa_cam.get_image_size(),
        pa_cam.get_max_solid_angle(),
        pa_cam.get_valid_radius(),
    )


SAMPLE_CAMERAS = {
    "pinhole": Pinhole((300.0, 310.0, 319.5, 239.5), 640, 480, math.radians(60)),
    "kb4": KB4((240.0, 241.0, 320.2, 238.7, 0.012, -0.021, 0.0034, -0.0006), 640, 480, 1.45),
    "fisheye624": Fisheye624(
        (
            241.09,
            316.64,
            237.02,
            -0.0256,
            0.0985,
            -0.0675,
            0.00948,
            0.00233,
            -0.000575,
            0.00115,
            -0.0015,
            -0.00123,
            -0.00012,
            0.00229,
            -5.6e-05,
        ),
        640,
        480,
        1.4,
        330.0,
    ),
    "fisheye62": Fisheye62(
        (
            237.3,
            237.5,
            318.8,
            239.6,
            -0.0207,
            0.1058,
            -0.0927,
            0.0332,
            -0.0066,
            0.0006,
            -0.00073,
            -0.00056,
        ),
        640,
        480,
        1.4,
        330.0,
    ),
}


# ------------------------------------------------------------------ references
def test_kb4_matches_opencv_fisheye():
    cam = SAMPLE_CAMERAS["kb4"]
    rays = random_rays(5000, 1.45, seed=1)
    fx, fy, cx, cy, *k = cam.params
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    ref, _ = cv2.fisheye.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, np.array(k))
    assert np.abs(cam.project(rays) - ref.reshape(-1, 2)).max() < 1e-6


@needs_reference
@pytest.mark.parametrize("label", ["camera-slam-left", "camera-slam-right", "camera-rgb"])
def test_fisheye624_matches_projectaria(aria_device, label):
    pa = aria_device.get_camera_calib(label)
    cam = aria_model(pa)
    rays = random_rays(3000, cam.max_ray_angle, seed=2)
    ref = np.array([pa.project_no_checks(r) for r in rays])
    assert np.abs(cam.project(rays) - ref).max() < 1e-4
    pixels = ref[:500]
    ref_rays = unit(np.array([pa.unproject_no_checks(p) for p in pixels]))
    assert np.abs(cam.unproject(pixels) - ref_rays).max() < 1e-9


@needs_reference
def test_validity_mask_matches_projectaria(aria_device):
    pa = aria_device.get_camera_calib("camera-slam-left")
    cam = aria_model(pa)
    rays = random_rays(4000, math.pi, seed=3)  # the whole sphere, behind the camera too
    ours = cam.valid(rays)
    theirs = np.array([pa.project(r) is not None for r in rays])
    assert 0.2 < ours.mean() < 0.5
    assert np.array_equal(ours, theirs)


@needs_reference
def test_rescale_matches_projectaria(aria_device):
    pa = aria_device.get_camera_calib("camera-slam-right")
    cam = aria_model(pa)
    for size, scale, offset in (((160, 120), 0.25, (0.0, 0.0)), ((320, 230), 0.5, (0.0, 10.0))):
        ref = pa.rescale(np.array(size), scale, np.array(offset))
        ours = cam.rescale(scale, offset)
        assert ours.size == tuple(ref.get_image_size())
        np.testing.assert_allclose(ours.params, ref.get_projection_params(), rtol=0, atol=1e-12)
        assert ours.valid_radius == pytest.approx(ref.get_valid_radius(), abs=1e-12)
        rays = random_rays(200, 1.3, seed=4)
        want = np.array([ref.project_no_checks(r) for r in rays])
        assert np.abs(ours.project(rays) - want).max() < 1e-9


@needs_reference
def test_fisheye62_matches_umetrack_formula():
    """Our fisheye62 with the parameter mapping equals UmeTrack's own FishEye62 formula."""
    cam_json = json.loads(UMETRACK_JSON.read_text())["intrinsics"][1]
    c = cam_json
    ours = Fisheye62(
        (
            c["fx"],
            c["fy"],
            c["cx"],
            c["cy"],
            c["k1"],
            c["k2"],
            c["k3"],
            c["k4"],
            c["k5"],
            c["k6"],
            c["p1"],
            c["p2"],
        ),
        636,
        480,
        1.4,
    )
    rays = random_rays(2000, 1.4, seed=5)
    # UmeTrack (lib/common/camera.py): p = atan2(r, z) (x, y) / r, radial in |p|^2,
    # then tangential with p1 on x and p2 on y, then f and c.
    r = np.linalg.norm(rays[:, :2], axis=1, keepdims=True)
    p = np.arctan2(r, rays[:, 2:]) * rays[:, :2] / r
    r2 = (p * p).sum(-1, keepdims=True)
    ks = [c["k1"], c["k2"], c["k3"], c["k4"], c["k5"], c["k6"]]
    uv = p * (1 + sum(k * r2 ** (i + 1) for i, k in enumerate(ks)))
    x, y = uv[:, 0], uv[:, 1]
    x2, y2, xy, rr = x * x, y * y, x * y, x * x + y * y
    xd = x + 2 * c["p2"] * xy + c["p1"] * (rr + 2 * x2)
    yd = y + 2 * c["p1"] * xy + c["p2"] * (rr + 2 * y2)
    want = np.stack((xd * c["fx"] + c["cx"], yd * c["fy"] + c["cy"]), -1)
    assert np.abs(ours.project(rays) - want).max() < 1e-9


# ------------------------------------------------------------------ self-consistency
@pytest.mark.parametrize("name", list(SAMPLE_CAMERAS))
def test_round_trip_over_the_valid_fov(name):
    cam = SAMPLE_CAMERAS[name]
    rays = random_rays(20000, cam.max_ray_angle, seed=6)
    ok = cam.valid(rays)
    uv = cam.project(rays[ok])
    assert ok.mean() > 0.5
    assert np.abs(cam.project(cam.unproject(uv)) - uv).max() < 1e-6
    assert np.abs(cam.unproject(uv) - unit(rays[ok])).max() < 1e-9


@pytest.mark.parametrize("name", list(SAMPLE_CAMERAS))
def test_numpy_and_torch_agree(name):
    cam = SAMPLE_CAMERAS[name]
    rays = random_rays(1000, cam.max_ray_angle, seed=7)
    uv_np = cam.project(rays)
    uv_t = cam.project(torch.from_numpy(rays))
    assert isinstance(uv_np, np.ndarray) and isinstance(uv_t, torch.Tensor)
    assert uv_t.dtype == torch.float64
    np.testing.assert_array_equal(uv_np, uv_t.numpy())
    np.testing.assert_array_equal(cam.unproject(uv_np), cam.unproject(uv_t).numpy())
    np.testing.assert_array_equal(cam.valid(rays), cam.valid(torch.from_numpy(rays)).numpy())
    uv32 = cam.project(rays.astype(np.float32))
    assert uv32.dtype == np.float32 and np.abs(uv32 - uv_np).max() < 0.05


@pytest.mark.parametrize("name", list(SAMPLE_CAMERAS))
def test_gradients_are_finite_and_correct(name):
    cam = SAMPLE_CAMERAS[name]
    rays = torch.tensor(random_rays(12, cam.max_ray_angle * 0.95, seed=8), requires_grad=True)
    params = torch.tensor(cam.params, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda r, p: cam.project(r, p), (rays, params))
    uv = cam.project(rays.detach()).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda u, p: cam.unproject(u, p), (uv, params))
    # a whole batch, including the optical axis exactly
    batch = torch.cat((torch.tensor([[0.0, 0.0, 1.0]], dtype=torch.float64), rays.detach()))
    batch.requires_grad_(True)
    cam.project(batch).sum().backward()
    assert torch.isfinite(batch.grad).all()
    centre = torch.tensor([cam.principal_point], dtype=torch.float64, requires_grad=True)
    cam.unproject(centre).sum().backward()
    assert torch.isfinite(centre.grad).all()


def test_optical_axis_and_batch_shapes():
    cam = SAMPLE_CAMERAS["fisheye624"]
    assert np.allclose(cam.project(np.array([0.0, 0.0, 2.0])), cam.principal_point)
    assert np.allclose(cam.unproject(np.array(cam.principal_point)), [0, 0, 1])
    pts = random_rays(24, 1.0).reshape(2, 3, 4, 3)
    assert cam.project(pts).shape == (2, 3, 4, 2)
    assert cam.unproject(cam.project(pts)).shape == (2, 3, 4, 3)
    assert cam.valid(pts).shape == (2, 3, 4)


def test_validity_limits():
    cam = SAMPLE_CAMERAS["fisheye624"]
    behind = np.array([[0.1, 0.0, -1.0], [0.0, 0.0, -1.0]])
    assert not cam.valid(behind).any()
    narrow = KB4((150.0, 150.0, 319.5, 239.5, 0.0, 0.0, 0.0, 0.0), 640, 480, 1.2)
    near = np.array([[math.sin(1.2 - 1e-3), 0, math.cos(1.2 - 1e-3)]])
    far = np.array([[math.sin(1.2 + 1e-3), 0, math.cos(1.2 + 1e-3)]])
    assert narrow.ray_angle(near)[0] < 1.2 < narrow.ray_angle(far)[0]
    assert narrow.pixel_valid(narrow.project(far))[0]  # in the image, but beyond the angle
    assert narrow.valid(near)[0] and not narrow.valid(far)[0]
    cx, cy = cam.principal_point
    assert cam.pixel_valid(np.array([[cx + 300.0, cy]]))[0]
    assert not cam.pixel_valid(np.array([[639.6, cy]]))[0]
    assert not cam.pixel_valid(np.array([[-0.6, cy], [cx, 479.6]])).any()
    corner = np.array([[0.0, 0.0]])  # 400 px from the centre, beyond the 330 px radius
    assert not cam.pixel_valid(corner)[0]
    assert SAMPLE_CAMERAS["kb4"].pixel_valid(corner)[0]  # no radius limit there
    assert not SAMPLE_CAMERAS["pinhole"].valid(np.array([[1.0, 0.0, 0.0]]))[0]


@pytest.mark.parametrize("name", list(SAMPLE_CAMERAS))
def test_rescale_rule(name):
    cam = SAMPLE_CAMERAS[name]
    small = cam.rescale(0.25)
    assert small.size == (160, 120)
    (fx, fy), (cx, cy) = cam.focal, cam.principal_point
    assert small.focal == pytest.approx((fx / 4, fy / 4))
    assert small.principal_point == pytest.approx(((cx + 0.5) / 4 - 0.5, (cy + 0.5) / 4 - 0.5))
    rays = random_rays(100, 1.0, seed=9)
    # the same ray lands on the same spot of the scene: pixel edges map to edges
    assert np.allclose((cam.project(rays) + 0.5) / 4 - 0.5, small.project(rays), atol=1e-9)
    padded = cam.rescale(1.0, origin_offset=(-2.0, 0.0))
    assert padded.size == (644, 480) and padded.principal_point == pytest.approx((cx + 2, cy))
    with pytest.raises(CameraParameterError, match="new_size"):
        cam.rescale(0.5, new_size=(300, 240))


def test_bad_parameters_name_the_field():
    with pytest.raises(CameraParameterError, match="params.*15 .*16"):
        make_camera("fisheye624", [1.0] * 14, (640, 480))
    with pytest.raises(CameraParameterError) as err:
        make_camera("nonsense", [1.0] * 4, (640, 480))
    assert err.value.field == "model"
    with pytest.raises(CameraParameterError, match="max_ray_angle"):
        make_camera("pinhole", [300, 300, 320, 240], (640, 480), max_ray_angle=1.8)
    with pytest.raises(CameraParameterError, match="image_size"):
        make_camera("kb4", [240, 240, 320, 240, 0, 0, 0, 0], (640, 0))
    with pytest.raises(CameraParameterError, match="focal"):
        make_camera("kb4", [-240, 240, 320, 240, 0, 0, 0, 0], (640, 480))
    assert set(MODELS) == {"pinhole", "kb4", "fisheye624", "fisheye62"}


# ------------------------------------------------------------------ quarter turns
@pytest.mark.parametrize("rig_name", ["quest2", "aria", "unrealego"])
def test_turned_camera_is_exact(rig_name):
    """A turned model projects every point where the original's pixel lands after the turn,
    and agrees on validity, for 0-3 clockwise quarter turns (all models of the shipped rigs)."""
    from simxr_data.cameras.rotate import turn_camera, turn_pixels
    from simxr_data.rig import load_rig

    rng = np.random.default_rng(4)
    p = rng.normal(size=(2000, 3))
    p[:, 2] = np.abs(p[:, 2]) + 0.05
    for c in load_rig(rig_name).cameras:
        cam = c.camera
        for k in range(4):
            turned, R = turn_camera(cam, k)
            assert turned.size == (cam.size if k % 2 == 0 else cam.size[::-1])
            expect = turn_pixels(cam.project(p), cam.size, k)
            assert np.abs(turned.project(p @ R.T) - expect).max() < 1e-9
            assert (turned.valid(p @ R.T) == cam.valid(p)).all()


def test_turned_image_matches_turned_pixels():
    from simxr_data.cameras.rotate import turn_image, turn_pixels

    image = np.arange(6 * 4, dtype=np.uint8).reshape(4, 6)  # 6 wide, 4 high
    for k in range(4):
        turned = turn_image(image, k)
        for u, v in ((0, 0), (5, 1), (2, 3)):
            u2, v2 = turn_pixels(np.array([u, v]), (6, 4), k).astype(int)
            assert turned[v2, u2] == image[v, u]
