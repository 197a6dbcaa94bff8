"""The image statistics on images of known noise, gain, vignetting, clipping and spectrum."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simxr_data.cameras.fov import image_rays
from simxr_data.realism.compare import compare_statistic, verdict
from simxr_data.realism.stats import (
    CENTRE_RHO,
    RING_RHO,
    frame_stats,
    geometry_of,
    grouped_median_abs,
    noise_estimate,
    valid_mask,
)
from simxr_data.rig import load_rig

SIZE = (160, 120)


@pytest.fixture(scope="module")
def geometry():
    """The Aria SLAM camera at the stored 160x120 (through the rig loader)."""
    rig = load_rig("aria").rescaled(SIZE)
    return geometry_of(rig.cameras[0].camera)


def _smooth(level: float = 100.0) -> np.ndarray:
    """A smooth scene [120, 160] float: a slow ramp and a gentle wave (no noise)."""
    u, v = np.meshgrid(np.arange(SIZE[0]), np.arange(SIZE[1]))
    return level + 0.08 * u + 8.0 * np.sin(v / 15.0)


def _to_uint8(x: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(x), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("sigma", [0.7, 2.0, 5.0])
def test_noise_of_known_white_noise(geometry, sigma):
    rng = np.random.default_rng(1)
    image = _to_uint8(_smooth() + rng.normal(0.0, sigma, (SIZE[1], SIZE[0])))
    expected = math.sqrt(sigma**2 + 1 / 12)  # the 8-bit rounding adds its own 1/12 DN^2
    assert noise_estimate(image, geometry.valid) == pytest.approx(expected, rel=0.06)
    assert frame_stats(image, geometry).values["noise"] == pytest.approx(expected, rel=0.06)


def test_noise_ignores_clipped_pixels_and_edges(geometry):
    rng = np.random.default_rng(2)
    scene = _smooth()
    scene[:, 80:] += 120.0  # one hard edge across the image
    scene[:30] = 300.0  # saturated rows: no noise to see there
    image = _to_uint8(scene + rng.normal(0.0, 2.0, scene.shape))
    assert noise_estimate(image, geometry.valid) == pytest.approx(math.sqrt(4 + 1 / 12), rel=0.08)


def test_grouped_median_interpolates_integers():
    assert grouped_median_abs(np.array([0, 0, 1, 1, 1, 1, 2, 2])) == pytest.approx(0.5 + (4 - 2) / 4)
    assert grouped_median_abs(np.array([-3, 3, 3, 3])) == pytest.approx(2.5 + 2 / 4)
    assert grouped_median_abs(np.zeros(10)) == pytest.approx(0.25)


def test_gain_scales_mean_contrast_and_gradient(geometry):
    scene = 0.4 * _power_law_field(2.0)  # textured: gradients of several DN per pixel
    base, doubled = _to_uint8(scene), _to_uint8(2.0 * scene)
    a, b = frame_stats(base, geometry).values, frame_stats(doubled, geometry).values
    assert b["mean"] == pytest.approx(2 * a["mean"], rel=0.01)
    assert b["contrast"] == pytest.approx(2 * a["contrast"], rel=0.02)
    assert b["gradient_p90"] == pytest.approx(2 * a["gradient_p90"], rel=0.1)
    valid = geometry.valid
    assert a["mean"] == pytest.approx(float(base[valid].mean()), abs=1e-9)
    assert a["contrast"] == pytest.approx(float(base[valid].std()), abs=1e-9)


@pytest.mark.parametrize("loss", [0.0, 0.3, 0.6])
def test_vignetting_of_a_known_falloff(geometry, loss):
    """A flat grey scene under ``1 - loss rho^2``: the ring-over-centre ratio and the profile
    are the fall-off's own."""
    rho = geometry.rho
    image = _to_uint8(200.0 * (1.0 - loss * rho**2))
    stats = frame_stats(image, geometry)
    valid = geometry.valid
    centre = (1 - loss * rho**2)[valid & (rho < CENTRE_RHO)].mean()
    ring = (1 - loss * rho**2)[valid & (rho >= RING_RHO[0]) & (rho < RING_RHO[1])].mean()
    assert stats.values["vignetting"] == pytest.approx(ring / centre, abs=0.01)
    mid = 0.55  # the profile's 6th bin covers rho 0.5 .. 0.6
    assert stats.profile[5] == pytest.approx((1 - loss * mid**2) / centre, abs=0.02)
    assert all(b <= a + 0.01 for a, b in zip(stats.profile, stats.profile[1:]))  # falls outwards


def test_saturated_and_black_shares(geometry):
    image = np.full((SIZE[1], SIZE[0]), 120, np.uint8)
    valid = geometry.valid
    flat = np.flatnonzero(valid.ravel())
    image.ravel()[flat[: flat.size // 10]] = 255
    image.ravel()[flat[flat.size - flat.size // 20 :]] = 0
    v = frame_stats(image, geometry).values
    assert v["saturated"] == pytest.approx((flat.size // 10) / flat.size)
    assert v["black"] == pytest.approx((flat.size // 20) / flat.size)


def _power_law_field(beta: float, n: int = 160, seed: int = 3) -> np.ndarray:
    """A random field [120, 160] whose power spectrum falls as f^-beta."""
    rng = np.random.default_rng(seed)
    fy, fx = np.meshgrid(np.fft.fftfreq(n), np.fft.fftfreq(n), indexing="ij")
    f = np.hypot(fx, fy)
    f[0, 0] = 1.0
    spectrum = (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))) * f ** (-beta / 2)
    field = np.real(np.fft.ifft2(spectrum))[: SIZE[1], : SIZE[0]]
    return 128.0 + 30.0 * (field - field.mean()) / field.std()


@pytest.mark.parametrize("beta", [0.0, 2.0, 3.0])
def test_spectrum_slope_of_power_law_fields(geometry, beta):
    image = _to_uint8(_power_law_field(beta))
    assert frame_stats(image, geometry).values["spectrum_slope"] == pytest.approx(beta, abs=0.25)


def test_verdicts():
    syn = np.linspace(0.0, 10.0, 401)
    assert verdict(np.array([4.0, 5.0, 6.0]), syn) == "covered"
    assert verdict(np.array([-1.0, 5.0, 6.0]), syn) == "below"
    assert verdict(np.array([4.0, 5.0, 11.0]), syn) == "above"
    assert verdict(np.array([-1.0, 5.0, 11.0]), syn) == "wider"
    row = compare_statistic("noise", np.array([1.0, np.nan, 2.0]), syn)
    assert row.verdict == "covered" and row.real[0] == pytest.approx(1.05)
    assert row.real_ranks[0] == pytest.approx(100 * np.mean(syn <= 1.05))
    assert compare_statistic("noise", np.array([np.nan]), syn).verdict == "undefined"


def test_valid_mask_is_the_exact_one():
    """The coarse-grid valid mask equals the per-pixel one of ``image_rays``."""
    camera = load_rig("aria").rescaled((240, 180)).cameras[1].camera
    np.testing.assert_array_equal(valid_mask(camera), image_rays(camera)[1])
