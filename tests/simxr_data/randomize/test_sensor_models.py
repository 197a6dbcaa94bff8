"""The sensor models: the calibrated Aria model's noise drawn at the sensor size, its ranges
against the shipped measured vignetting, and the generic model's draws unchanged."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from simxr_data.errors import InputError
from simxr_data.randomize.sampler import DomainRandomizer
from simxr_data.randomize.sensor import (
    ARIA_SLAM,
    GENERIC,
    SENSOR_MODELS,
    SensorParams,
    apply_sensor,
    sample_sensor,
)
from simxr_data.randomness import rng_for
from simxr_data.render.dataset_plan import RenderConfig, make_plan, sensor_scale
from simxr_data.rig import load_rig

PARAMS = SensorParams(exposure=1.0, gain=1.0, full_well=10000.0, read_noise=0.4, blur_sigma=0.0, vignetting=0.0)


def _flat(level: float, size=(160, 120)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A flat luminance image giving ``level`` DN at exposure 1, no vignetting, all valid."""
    w, h = size
    return np.full((h, w), level / 255.0, np.float32), np.zeros((h, w), np.float32), np.ones((h, w), bool)


def _sensor_std(level: float, p: SensorParams) -> float:
    """The model's noise std (DN) of one sensor pixel at ``level`` DN."""
    return math.sqrt(level * 255.0 * p.gain / p.full_well + (p.read_noise * p.gain) ** 2)


@pytest.mark.parametrize("gain", [0.5, 1.6])
def test_noise_at_the_sensor_size_is_averaged_by_the_area_downsampling(gain):
    """Drawn at 4x4 sensor pixels per stored pixel, the stored noise is the sensor pixels'
    std / 4 (plus the sensor's and the stored image's 8-bit rounding); drawn at the stored
    size it is the full std: the generic model's place."""
    level, p = 80.3, dataclasses.replace(PARAMS, gain=gain)
    image, r2, valid = _flat(level)
    at_sensor = apply_sensor(image, p, r2, valid, 7, sensor_scale=4).astype(np.float64)
    at_stored = apply_sensor(image, p, r2, valid, 7).astype(np.float64)
    sigma = _sensor_std(level, p)
    assert at_stored.std() == pytest.approx(math.sqrt(sigma**2 + 1 / 12), rel=0.05)
    assert at_sensor.mean() == pytest.approx(level, abs=0.25)  # the stored 8 bits round the average
    expected = math.sqrt((sigma**2 + 1 / 12) / 16)  # 16 independent sensor pixels, each rounded
    assert expected - 0.05 < at_sensor.std() < expected + 0.3  # the final rounding adds up to 0.5 DN
    assert at_sensor.std() < at_stored.std() / 2.5


def test_sensor_size_saturates_each_sensor_pixel():
    """Near full scale the sensor pixels clip before they are averaged: the stored mean falls
    below the signal, as on a real sensor (not above, as clipping after averaging would not)."""
    p = dataclasses.replace(PARAMS, gain=40.0)  # about 16 DN of noise per sensor pixel
    image, r2, valid = _flat(250.0)
    out = apply_sensor(image, p, r2, valid, 3, sensor_scale=4).astype(np.float64)
    assert 240.0 < out.mean() < 249.0


def test_sensor_size_output_is_deterministic_and_masked():
    image, r2, valid = _flat(100.0)
    valid[:, :10] = False
    a = apply_sensor(image, PARAMS, r2, valid, 11, sensor_scale=4)
    assert np.array_equal(a, apply_sensor(image, PARAMS, r2, valid.astype(np.float32), 11, sensor_scale=4))
    assert not np.array_equal(a, apply_sensor(image, PARAMS, r2, valid, 12, sensor_scale=4))
    assert (a[:, :10] == 0).all() and (a[:, 10:] > 0).all()


def test_generic_draws_are_the_ones_before_models_were_named():
    """``generic`` draws exactly what the sampler drew before (the same six draws, the same
    ranges): renders of the default model keep their bytes."""
    rng_a, rng_b = rng_for(5, "x"), rng_for(5, "x")
    old = SensorParams(
        exposure=float(np.exp(rng_b.uniform(np.log(0.6), np.log(1.8)))),
        gain=float(np.exp(rng_b.uniform(0.0, np.log(4.0)))),
        full_well=float(rng_b.uniform(4000.0, 12000.0)),
        read_noise=float(rng_b.uniform(0.5, 3.0)),
        blur_sigma=float(0.0 if rng_b.uniform() < 0.5 else rng_b.uniform(0.3, 1.2)),
        vignetting=float(rng_b.uniform(0.0, 0.6)),
    )
    assert sample_sensor(rng_a) == old
    assert rng_a.uniform() == rng_b.uniform()  # and leaves the generator where it was


def test_aria_model_ranges():
    """As wide as the generic model in exposure (mean and contrast randomised at least as
    widely); conversion gain 255 gain / full well spanning the two recordings' measured
    photon-transfer slopes (0.0018 and 0.017 DN per DN, scripts/aria_photon_transfer.py); vignetting strength about the shipped
    profile's measured light loss at the valid radius."""
    assert ARIA_SLAM.exposure[0] <= GENERIC.exposure[0] and ARIA_SLAM.exposure[1] >= GENERIC.exposure[1]
    lo = 255.0 * ARIA_SLAM.gain[0] / ARIA_SLAM.full_well[1]
    hi = 255.0 * ARIA_SLAM.gain[1] / ARIA_SLAM.full_well[0]
    assert lo < 0.0018 and hi > 0.017
    rig = load_rig("aria")
    camera = rig.cameras[0].camera
    loss_at_valid_radius = 1.0 - float(
        rig.vignetting_profile.gain_at(camera.valid_radius / (0.5 * math.hypot(640, 480)))
    )
    assert ARIA_SLAM.vignetting[0] < loss_at_valid_radius < ARIA_SLAM.vignetting[1]
    draws = [sample_sensor(rng_for(0, "aria", i), "aria-slam") for i in range(200)]
    assert all(ARIA_SLAM.gain[0] <= d.gain <= ARIA_SLAM.gain[1] for d in draws)
    assert all(d.blur_sigma == 0 or ARIA_SLAM.blur_sigma[0] <= d.blur_sigma <= ARIA_SLAM.blur_sigma[1] for d in draws)
    assert set(SENSOR_MODELS) == {"generic", "aria-slam"}


def test_sensor_model_leaves_the_other_draws_alone():
    a = DomainRandomizer(3).draw("s", 4)
    b = DomainRandomizer(3, sensor_model="aria-slam").draw("s", 4)
    assert (a.outfit, a.lighting, a.background, a.scene) == (b.outfit, b.lighting, b.background, b.scene)
    assert a.sensor != b.sensor
    with pytest.raises(ValueError, match="sensor model"):
        DomainRandomizer(3, sensor_model="nikon")


def test_sensor_scale_of_a_plan(tmp_path):
    rig = load_rig("aria")
    assert sensor_scale("generic", rig, (160, 120)) == 1
    assert sensor_scale("aria-slam", rig, (160, 120)) == 4
    assert sensor_scale("aria-slam", rig, (640, 480)) == 1
    with pytest.raises(InputError, match="whole multiple"):
        make_plan(RenderConfig(out=tmp_path, rig="aria", output_size=(256, 192), sensor_model="aria-slam"))
    with pytest.raises(InputError, match="--sensor-model must be one of"):
        make_plan(RenderConfig(out=tmp_path, rig="aria", sensor_model="nikon"))
    generic = make_plan(RenderConfig(out=tmp_path, rig="aria"))
    aria = make_plan(RenderConfig(out=tmp_path, rig="aria", sensor_model="aria-slam"))
    assert generic.config_hash != aria.config_hash
