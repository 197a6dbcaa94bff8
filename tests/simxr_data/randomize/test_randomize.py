"""Domain randomisation: one seeded sampler; per-frame values vary, per-sequence values stay."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from simxr_data.body import anny_body
from simxr_data.errors import InputError
from simxr_data.randomize import (
    DomainRandomizer,
    apply_sensor,
    body_surface,
    garment_masks,
    list_photos,
)
from simxr_data.randomize.background import procedural_background
from simxr_data.randomize.colour import kelvin_to_rgb
from simxr_data.randomize.sensor import SensorParams, gaussian_noise
from simxr_data.skeleton import JOINT_INDEX


@pytest.fixture(scope="module")
def body():
    return anny_body()


def _aspects(draw):
    d = draw.to_dict()
    return {
        "background": json.dumps(d["background"], sort_keys=True),
        "lights": json.dumps(d["lighting"], sort_keys=True),
        "clothing": json.dumps(d["outfit"], sort_keys=True),
        "sensor": json.dumps(d["sensor"], sort_keys=True),
    }


def test_frame_mode_changes_every_value_every_frame():
    rz = DomainRandomizer(7, "frame")
    draws = [_aspects(rz.draw("seq-a", t)) for t in range(6)]
    for key in ("background", "lights", "clothing", "sensor"):
        values = [d[key] for d in draws]
        assert len(set(values)) == len(values), key  # different on every frame


def test_sequence_mode_keeps_values_and_sequences_differ():
    rz = DomainRandomizer(7, "sequence")
    draws = [rz.draw("seq-a", t) for t in range(5)]
    assert all(_aspects(d) == _aspects(draws[0]) for d in draws)
    assert _aspects(rz.draw("seq-b", 0)) != _aspects(draws[0])
    # the sensor noise itself is new every frame
    seeds = [s for t in range(3) for s in rz.noise_seeds("seq-a", t, ("cam0", "cam1")).values()]
    assert len(set(seeds)) == len(seeds) and rz.noise_seeds("seq-a", 2, ("cam0", "cam1"))["cam1"] == seeds[-1]
    a, b = gaussian_noise((4,), seeds[0]), gaussian_noise((4,), seeds[2])
    assert not np.allclose(a, b) and (gaussian_noise((4,), seeds[0]) == a).all()


def test_draws_are_reproducible_and_seeded():
    a, b = DomainRandomizer(3).draw("s", 11), DomainRandomizer(3).draw("s", 11)
    assert a.to_dict() == b.to_dict()
    assert DomainRandomizer(4).draw("s", 11).to_dict() != a.to_dict()
    json.dumps(a.to_dict())  # recordable as it is


def test_garment_regions(body):
    rz = DomainRandomizer(0)
    outfit = rz.draw("s", 0).outfit
    m = garment_masks(body, outfit)
    garments = [m[k] for k in ("top", "bottom", "shoes", "hair")]
    assert not np.any(np.sum(garments, axis=0) > 1)  # disjoint
    g = body.surface.group
    assert m["top"][g == JOINT_INDEX["Chest"]].mean() > 0.9
    assert m["shoes"][np.isin(g, [JOINT_INDEX["L_Toe"], JOINT_INDEX["R_Toe"]])].all()
    assert not m["top"][np.isin(g, [JOINT_INDEX["L_Hand"], JOINT_INDEX["R_Hand"]])].any()
    long = garment_masks(body, outfit.__class__(**{**outfit.__dict__, "sleeve": 1.0}))
    short = garment_masks(body, outfit.__class__(**{**outfit.__dict__, "sleeve": 0.1}))
    assert long["top"].sum() > short["top"].sum() + 500


def test_clothing_albedo_varies_per_frame(body):
    rz = DomainRandomizer(1)
    a = body_surface(body, rz.draw("s", 0).outfit).albedo
    b = body_surface(body, rz.draw("s", 1).outfit).albedo
    assert a.shape == (body.num_vertices, 3) and 0 <= a.min() and a.max() <= 1
    assert np.abs(a - b).mean() > 0.05


def test_patterns_make_texture():
    """Stripes, checks, noise and prints mix two colours over the surface."""
    from simxr_data.randomize.clothing import Garment, pattern_mix

    p = np.random.default_rng(0).uniform(-0.5, 0.5, size=(4000, 3))
    for kind in ("stripes", "checks", "noise", "prints"):
        g = Garment(kind, (1, 0, 0), (0, 0, 1), 0.05, (0.0, 0.0, 1.0), 0.0, 5, 0.1)
        t = pattern_mix(g, p)
        assert 0.02 < t.mean() < 0.98 and t.std() > 0.1, kind
    assert np.all(pattern_mix(Garment("solid", (1, 0, 0), (0, 0, 1), 0.05, (0, 0, 1), 0, 5, 0.1), p) == 0)


def test_backgrounds(tmp_path):
    a, b = procedural_background(5), procedural_background(5)
    assert a.shape == (6, 50, 50) and a.dtype == np.float32 and np.array_equal(a, b)
    assert 0.0 <= a.min() and a.max() <= 1.0 and a.std() > 0.02
    assert not np.array_equal(a, procedural_background(6))
    with pytest.raises(InputError):
        list_photos(tmp_path)  # empty folder
    cv2.imwrite(str(tmp_path / "room.png"), np.full((40, 60, 3), 128, np.uint8))
    rz = DomainRandomizer(0, photos=list_photos(tmp_path))
    draw = rz.draw("s", 0)
    assert draw.background.source == "photo" and draw.background.photo == "room.png"
    faces = rz.background(draw.background).faces
    assert faces.shape == (6, 130, 130) and np.allclose(faces, 128 / 255, atol=1e-6)


def test_colour_temperature():
    warm, cool = kelvin_to_rgb(2700), kelvin_to_rgb(8000)
    assert warm[0] > warm[2] and cool[2] > cool[0]
    assert max(warm) == pytest.approx(1.0) and max(cool) == pytest.approx(1.0)


def test_sensor_model():
    img = np.full((60, 80), 0.4, np.float32)
    r2 = np.zeros_like(img)
    valid = np.ones(img.shape, bool)
    valid[:, :10] = False
    base = {"exposure": 1.0, "full_well": 6000.0, "read_noise": 1.0, "blur_sigma": 0.0, "vignetting": 0.0}
    low = apply_sensor(img, SensorParams(gain=1.0, **base), r2, valid, 1)
    high = apply_sensor(img, SensorParams(gain=4.0, **base), r2, valid, 1)
    assert low.dtype == np.uint8 and (low[:, :10] == 0).all()
    assert abs(low[valid].mean() - 0.4 * 255) < 2
    # shot (Poisson variance: 102 DN x 255 / 6000 DN per e-) + read (1 DN) + rounding (1/12)
    assert abs(low[valid].std() - np.sqrt(0.4 * 255 * 255 / 6000 + 1.0 + 1 / 12)) < 0.15
    assert high[valid].std() > 1.5 * low[valid].std()  # more gain, more noise
    bright = apply_sensor(img, SensorParams(gain=1.0, **{**base, "exposure": 1.5}), r2, valid, 1)
    assert bright[valid].mean() > low[valid].mean() * 1.4
    vign = apply_sensor(img, SensorParams(gain=1.0, **{**base, "vignetting": 0.6}), np.full_like(img, 1.0), valid, 1)
    assert abs(vign[valid].mean() - 0.4 * low[valid].mean()) < 2  # 60 % lost at the edge


def test_choose_is_numpy_choice():
    """``choose`` draws what ``Generator.choice`` draws (value and generator state)."""
    from simxr_data.randomness import choose

    kinds, p = ("a", "b", "c", "d", "e"), (0.3, 0.2, 0.15, 0.2, 0.15)
    for seed in range(200):
        r1, r2 = np.random.default_rng(seed), np.random.default_rng(seed)
        for _ in range(5):
            assert r1.choice(kinds, p=p) == choose(r2, kinds, p)
            assert r1.choice([0.5, 1.5, 2.5]) == choose(r2, [0.5, 1.5, 2.5])
        assert r1.random() == r2.random()
