"""The camera sensor: vignetting and blur (optics), exposure, gain, shot and read noise.

Applied to the monochrome image at the stored size, in this order::

    s  = blur(L * (1 - vignetting * r^2)) * exposure     # signal, 1 = full scale
    e  = Poisson-like(s * full_well / gain)              # photo-electrons (shot noise)
    DN = 255 * e * gain / full_well + N(0, read_noise * gain)

then rounded to uint8 and set to 0 outside the camera's valid region. Shot
noise is Gaussian with the Poisson variance (``e + sqrt(e) N(0, 1)``); shot
and read noise, independent Gaussians, are drawn as their sum: one normal
draw per pixel, ``DN = 255 s + N(0, 1) sqrt(255 s (255 gain / full_well) +
(read_noise gain)^2)`` (the same distribution as drawing them apart), from
OpenCV's generator (``cv2.randn``, about 4x faster than numpy's here) seeded
per image (31-bit seeds, see :meth:`DomainRandomizer.noise_seeds`). ``L`` is
the rendered luminance (1 = white surface under unit light), ``r`` the angle of
each pixel's ray from the optical axis over the camera's maximum ray angle (so
``vignetting`` is the light lost at the edge of the field of view).

Where the noise is drawn (``sensor_scale``): the ``generic`` model draws it at the
stored size, one draw per stored pixel (``sensor_scale`` 1). A model of a real camera
draws it where the real camera does, at the sensor size: each stored pixel is the area
average of ``sensor_scale`` x ``sensor_scale`` sensor pixels, each with its own shot and
read noise, rounded and saturated to 8 bits, as a real headset's frames are before they
are shrunk to the stored size (``cv2.INTER_AREA``, as ``adt-shards`` shrinks real
frames). The signal is the same over the sensor pixels of one stored pixel (the
renderer's luminance is already their area average). ``blur_sigma`` is in the pixels the
noise is drawn at (sensor pixels), applied at the stored size as ``blur_sigma /
sensor_scale``.

Models (:data:`SENSOR_MODELS`, :func:`sample_sensor`): ``generic`` (the ranges below,
wide, at the stored size) and ``aria-slam``, calibrated on real Aria SLAM frames
(docs/rendering.md, "Sensor models"; docs/results/realism/).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SensorParams:
    """One draw of the sensor model (see module doc; noise std in 8-bit DN)."""

    exposure: float
    gain: float
    full_well: float
    read_noise: float
    blur_sigma: float
    vignetting: float


@dataclass(frozen=True)
class SensorRanges:
    """The ranges one sensor model draws from: ``exposure`` and ``gain`` log-uniform,
    ``full_well`` (e-), ``read_noise`` (DN at unit gain) and ``vignetting`` uniform,
    ``blur_sigma`` (px where the noise is drawn) 0 with probability ``sharp_share``, else uniform."""

    exposure: tuple[float, float]
    gain: tuple[float, float]
    full_well: tuple[float, float]
    read_noise: tuple[float, float]
    blur_sigma: tuple[float, float]
    sharp_share: float
    vignetting: tuple[float, float]


#: today's wide model, noise at the stored size
GENERIC = SensorRanges((0.6, 1.8), (1.0, 4.0), (4000.0, 12000.0), (0.5, 3.0), (0.3, 1.2), 0.5, (0.0, 0.6))
#: Aria Gen1 SLAM cameras, calibrated on two real recordings (docs/results/realism/): the
#: photon-transfer slopes measured on their frames at 640x480 (noise variance against signal:
#: 0.0018 and 0.017 DN per DN, scripts/aria_photon_transfer.py) lie inside 255 gain / full well
#: = 0.0009 .. 0.05; read noise below 0.5 DN (below what 8 bits resolve on both); exposure a
#: little wider than the generic model's at both ends (its vignetting is never weaker than 33 %
#: and its sensor pixels saturate before they are averaged), so mean and contrast are
#: randomised at least as widely; blur up to 1 sensor pixel;
#: vignetting strength about the shipped measured profile's light loss at the valid radius
#: (0.41, :mod:`simxr_data.rig.vignetting`), +-20 %.
ARIA_SLAM = SensorRanges((0.55, 2.2), (0.04, 1.6), (8000.0, 12000.0), (0.1, 0.5), (0.2, 1.0), 0.5, (0.33, 0.5))
SENSOR_MODELS: dict[str, SensorRanges] = {"generic": GENERIC, "aria-slam": ARIA_SLAM}
#: models whose noise is drawn at the sensor size (the rig's native image size)
AT_SENSOR_SIZE = ("aria-slam",)


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def sample_sensor(rng: np.random.Generator, model: str = "generic") -> SensorParams:
    """One draw of sensor ``model`` (:data:`SENSOR_MODELS`); ``generic``: exposure 0.6-1.8 and
    gain 1-4 (log-uniform), full well 4000-12000 e-, read noise 0.5-3 DN, blur sigma 0 (half
    the time) or 0.3-1.2 px, vignetting 0-60 % at the edge. Every model takes the same six
    draws from ``rng`` in the same order."""
    r = SENSOR_MODELS[model]
    exposure = _log_uniform(rng, *r.exposure)
    gain = _log_uniform(rng, *r.gain)
    return SensorParams(
        exposure=exposure,
        gain=gain,
        full_well=float(rng.uniform(*r.full_well)),
        read_noise=float(rng.uniform(*r.read_noise)),
        blur_sigma=float(0.0 if rng.uniform() < r.sharp_share else rng.uniform(*r.blur_sigma)),
        vignetting=float(rng.uniform(*r.vignetting)),
    )


def gaussian_noise(shape: tuple[int, ...], seed: int) -> np.ndarray:
    """Standard normal samples [shape] float32, determined by ``seed`` (1 .. 2^31 - 1) alone
    (OpenCV's generator, re-seeded for every call)."""
    out = np.empty(shape, np.float32)
    cv2.setRNGSeed(int(seed))
    cv2.randn(out, 0.0, 1.0)
    return out


def apply_sensor(
    image: np.ndarray,
    params: SensorParams,
    radius2: np.ndarray,
    valid: np.ndarray,
    noise_seed: int,
    sensor_scale: int = 1,
) -> np.ndarray:
    """The sensor's 8-bit image [h, w] of a luminance image [h, w] (float32, 1 = white);
    ``radius2`` [h, w] float32 is (ray angle / max ray angle)^2 of each pixel, at most 1;
    ``valid`` [h, w] marks the camera's valid pixels (bool, or float32 1 / 0: saves a
    conversion per image); ``noise_seed`` seeds this image's noise (:func:`gaussian_noise`);
    ``sensor_scale`` > 1 draws the noise at the sensor size, that many sensor pixels per
    stored pixel each way (module doc)."""
    s = image * (np.float32(1.0) - np.float32(params.vignetting) * radius2)
    if params.blur_sigma > 0:
        s = cv2.GaussianBlur(s, (0, 0), params.blur_sigma / sensor_scale)
    s *= np.float32(255.0 * params.exposure)
    np.clip(s, 0.0, np.float32(4.0 * 255.0), out=s)  # signal in DN
    if sensor_scale > 1:
        return _at_sensor_size(s, params, valid, noise_seed, sensor_scale)
    std = s * np.float32(255.0 * params.gain / params.full_well)  # DN per electron
    std += np.float32((params.read_noise * params.gain) ** 2)
    np.sqrt(std, out=std)
    dn = gaussian_noise(s.shape, noise_seed)
    dn *= std
    dn += s
    # rounded to the nearest (ties to even, as np.rint), saturated to 0..255 and black outside
    # the valid region, in one OpenCV product
    mask = valid if valid.dtype == np.float32 else valid.astype(np.float32)
    return cv2.multiply(dn, mask, dtype=cv2.CV_8U)


def _at_sensor_size(s: np.ndarray, params: SensorParams, valid: np.ndarray, noise_seed: int, k: int) -> np.ndarray:
    """Signal ``s`` [h, w] (DN) of the stored pixels -> k x k sensor pixels each with shot and
    read noise, 8-bit, area-averaged back to [h, w] uint8, black outside ``valid``."""
    h, w = s.shape
    big = cv2.resize(s, (w * k, h * k), interpolation=cv2.INTER_NEAREST)
    std = big * np.float32(255.0 * params.gain / params.full_well)
    std += np.float32((params.read_noise * params.gain) ** 2)
    np.sqrt(std, out=std)
    dn = gaussian_noise(big.shape, noise_seed)
    dn *= std
    dn += big
    sensor = np.empty(big.shape, np.uint8)
    cv2.convertScaleAbs(np.maximum(dn, 0.0, out=dn), sensor)  # rounded, saturated at 255: the sensor's 8 bits
    small = cv2.resize(sensor, (w, h), interpolation=cv2.INTER_AREA)
    mask = valid if valid.dtype == np.float32 else valid.astype(np.float32)
    return cv2.multiply(small, mask.astype(np.uint8), dtype=cv2.CV_8U)
