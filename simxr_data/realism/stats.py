"""Per-frame image statistics of monochrome 8-bit camera images, inside the camera's valid region.

Each statistic is a number per image (grey levels are 8-bit DN, 0..255; pixels at the
size the image is given in, the dataset's output size in ``simxr-data realism``):

* ``mean``, ``contrast``: mean and standard deviation of the valid pixels (DN);
* ``noise``: the robust Laplacian estimate of white-noise std (DN): the image filtered
  with Immerkaer's kernel ``[[1,-2,1],[-2,4,-2],[1,-2,1]]`` (6 sigma for white noise of
  std sigma, zero on planes), ``1.4826 median|.| / 6`` over the valid pixels whose 3x3
  neighbourhood is valid and neither saturated nor black (the median ignores edges; interpolated within integer classes, :func:`grouped_median_abs`);
* ``saturated``, ``black``: share of valid pixels at 255 and at 0;
* ``vignetting``: the mean grey level in the outer ring (0.75 .. 0.95 of the valid
  radius about the principal point) over the mean of the central disc (below 0.25): 1 is
  no fall-off; the whole radial profile (:data:`PROFILE_EDGES`, the same normalisation)
  is kept beside it;
* ``gradient_p50``, ``gradient_p90``: median and 90th percentile of the gradient
  magnitude (Sobel 3x3 / 8, DN per pixel); the histogram over :data:`GRADIENT_EDGES` is kept;
* ``spectrum_slope``: beta of a power spectrum falling as ``f^-beta``: least-squares
  slope of log power against log frequency, the power radially averaged over the largest
  square about the principal point inside the valid region (Hann window, mean removed),
  frequencies from 2 cycles per square up to 0.9 of Nyquist (natural images: about 2;
  white noise: 0; blur steepens it, noise flattens it).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..cameras import CameraModel
from ..cameras.fov import image_rays, valid_pixels_and_rays

#: the scalar statistics, in report order: key -> (label, unit)
STATISTICS: dict[str, tuple[str, str]] = {
    "mean": ("mean grey level", "DN"),
    "contrast": ("contrast (std)", "DN"),
    "noise": ("noise (robust Laplacian)", "DN"),
    "saturated": ("saturated share (255)", "share"),
    "black": ("black share (0)", "share"),
    "vignetting": ("vignetting (edge / centre)", "ratio"),
    "gradient_p50": ("gradient magnitude, median", "DN/px"),
    "gradient_p90": ("gradient magnitude, 90th pct", "DN/px"),
    "spectrum_slope": ("power-spectrum slope (beta)", "-"),
}
#: radial profile bins: normalised radius (distance from the principal point / valid radius)
PROFILE_EDGES = np.linspace(0.0, 1.0, 11)
#: gradient-magnitude histogram bins (DN per pixel)
GRADIENT_EDGES = np.array([0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, np.inf])
LAPLACIAN = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)
MAD_TO_STD = 1.4826
CENTRE_RHO, RING_RHO = 0.25, (0.75, 0.95)


@dataclass(frozen=True, eq=False)
class ImageGeometry:
    """Where the statistics look in an image of one camera at one size: ``valid`` [h, w] bool,
    ``rho`` [h, w] distance from the principal point over the valid radius, ``square``
    (x0, y0, side) the largest square about the principal point inside the valid region."""

    valid: np.ndarray
    rho: np.ndarray
    square: tuple[int, int, int]

    @property
    def size(self) -> tuple[int, int]:
        return (self.valid.shape[1], self.valid.shape[0])


def valid_mask(camera: CameraModel, stride: int = 4) -> np.ndarray:
    """The valid pixels [h, w] bool of ``camera`` (as :func:`~simxr_data.cameras.fov.image_rays`
    marks them), found on a grid of every ``stride``-th pixel and decided exactly wherever
    that grid changes within a cell (the valid region is one blob, far wider than a cell):
    a tenth of the unprojections at 640x480."""
    w, h = camera.size
    if w * h <= 40_000:
        return image_rays(camera)[1]
    us, vs = np.arange(0, w, stride, dtype=np.float64), np.arange(0, h, stride, dtype=np.float64)
    grid = np.stack(np.meshgrid(us, vs), -1)
    coarse = valid_pixels_and_rays(camera, grid)[1].astype(np.uint8)
    kernel = np.ones((3, 3), np.uint8)
    unsure_coarse = cv2.dilate(coarse, kernel) != cv2.erode(coarse, kernel)
    up = np.repeat(np.repeat(coarse, stride, 0), stride, 1)[:h, :w] > 0
    unsure = np.repeat(np.repeat(unsure_coarse, stride, 0), stride, 1)[:h, :w]
    unsure[:, -2 * stride :] = unsure[-2 * stride :, :] = True  # past the grid's last row and column
    unsure = cv2.dilate(unsure.astype(np.uint8), np.ones((2 * stride + 1, 2 * stride + 1), np.uint8)) > 0
    v, u = np.nonzero(unsure)
    up[v, u] = valid_pixels_and_rays(camera, np.stack([u, v], -1).astype(np.float64))[1]
    return up


def geometry_of(camera: CameraModel) -> ImageGeometry:
    """The :class:`ImageGeometry` of ``camera``'s image (its own size)."""
    valid = valid_mask(camera)
    h, w = valid.shape
    cx, cy = camera.principal_point
    u, v = np.meshgrid(np.arange(w, dtype=np.float64) - cx, np.arange(h, dtype=np.float64) - cy)
    r = np.hypot(u, v)
    radius = float(r[valid].max()) if valid.any() else 1.0
    if camera.valid_radius is not None:
        radius = min(radius, float(camera.valid_radius))
    return ImageGeometry(valid, r / radius, _valid_square(valid, cx, cy))


def _valid_square(valid: np.ndarray, cx: float, cy: float) -> tuple[int, int, int]:
    """The largest square (x0, y0, side) centred near (cx, cy) with every pixel valid."""
    h, w = valid.shape
    x, y = round(cx), round(cy)
    best = (x, y, 1)
    for half in range(1, max(w, h)):
        x0, y0, x1, y1 = x - half, y - half, x + half, y + half
        if x0 < 0 or y0 < 0 or x1 >= w or y1 >= h or not valid[y0 : y1 + 1, x0 : x1 + 1].all():
            break
        best = (x0, y0, 2 * half + 1)
    return best


@dataclass(frozen=True)
class FrameStats:
    """The statistics of one image: ``values`` (key of :data:`STATISTICS` -> number), the
    radial ``profile`` (mean DN per :data:`PROFILE_EDGES` bin over the central disc's mean;
    NaN where a bin holds no valid pixel) and the ``gradient_histogram`` (shares per
    :data:`GRADIENT_EDGES` bin)."""

    values: dict[str, float]
    profile: tuple[float, ...]
    gradient_histogram: tuple[float, ...]


def noise_estimate(image: np.ndarray, valid: np.ndarray) -> float:
    """Robust Laplacian estimate of white-noise std (DN) of ``image`` [h, w] uint8 (module doc)."""
    f = cv2.filter2D(image.astype(np.float32), -1, LAPLACIAN, borderType=cv2.BORDER_REFLECT)
    usable = (valid & (image > 0) & (image < 255)).astype(np.uint8)
    usable = cv2.erode(usable, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
    if not usable.any():
        return float("nan")
    return float(MAD_TO_STD * grouped_median_abs(f[usable]) / 6.0)


def grouped_median_abs(values: np.ndarray) -> float:
    """The median of ``|values|`` for integer ``values``, interpolated within the integer's
    class (|x| = m stands for [m - 0.5, m + 0.5), 0 for [0, 0.5)): the plain median of
    integers moves in whole steps, far too coarse for noise below a few DN."""
    a = np.rint(np.abs(values)).astype(np.int64)
    counts = np.bincount(a)
    half = 0.5 * a.size
    cum = np.cumsum(counts)
    m = int(np.searchsorted(cum, half))
    below = float(cum[m - 1]) if m > 0 else 0.0
    lower, width = (0.0, 0.5) if m == 0 else (m - 0.5, 1.0)
    return lower + width * (half - below) / float(counts[m])


def spectrum_slope(image: np.ndarray, square: tuple[int, int, int]) -> float:
    """Power-spectrum slope beta inside ``square`` of ``image`` (module doc)."""
    x0, y0, n = square
    if n < 16:
        return float("nan")
    patch = image[y0 : y0 + n, x0 : x0 + n].astype(np.float64)
    patch -= patch.mean()
    window = np.hanning(n)
    power = np.abs(np.fft.fftshift(np.fft.fft2(patch * np.outer(window, window)))) ** 2
    c = n // 2
    fy, fx = np.meshgrid(np.arange(n) - c, np.arange(n) - c, indexing="ij")
    k = np.rint(np.hypot(fx, fy)).astype(int)
    kmax = int(0.9 * (n / 2))
    radial = np.bincount(k.ravel(), power.ravel(), minlength=kmax + 1)[: kmax + 1]
    counts = np.bincount(k.ravel(), minlength=kmax + 1)[: kmax + 1]
    ks = np.arange(2, kmax + 1)
    p = radial[ks] / np.maximum(counts[ks], 1)
    ok = p > 0
    if ok.sum() < 3:
        return float("nan")
    slope = np.polyfit(np.log(ks[ok]), np.log(p[ok]), 1)[0]
    return float(-slope)


def frame_stats(image: np.ndarray, geometry: ImageGeometry) -> FrameStats:
    """All statistics of ``image`` [h, w] uint8 of a camera with ``geometry`` (its size)."""
    if image.shape != geometry.valid.shape or image.dtype != np.uint8:
        raise ValueError(
            f"expected a {geometry.size[0]}x{geometry.size[1]} uint8 image, got {image.dtype} {image.shape}"
        )
    valid, rho = geometry.valid, geometry.rho
    px = image[valid].astype(np.float64)
    centre = px[rho[valid] < CENTRE_RHO].mean()
    ring = image[valid & (rho >= RING_RHO[0]) & (rho < RING_RHO[1])].astype(np.float64)
    gx = cv2.Sobel(image, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(image, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    inner = cv2.erode(valid.astype(np.uint8), np.ones((3, 3), np.uint8), borderValue=0) > 0
    grad = np.hypot(gx, gy)[inner].astype(np.float64)
    values = {
        "mean": float(px.mean()),
        "contrast": float(px.std()),
        "noise": noise_estimate(image, valid),
        "saturated": float(np.mean(px >= 255)),
        "black": float(np.mean(px <= 0)),
        "vignetting": float(ring.mean() / centre) if centre > 0 and ring.size else float("nan"),
        "gradient_p50": float(np.percentile(grad, 50)),
        "gradient_p90": float(np.percentile(grad, 90)),
        "spectrum_slope": spectrum_slope(image, geometry.square),
    }
    sums = np.bincount(np.digitize(rho[valid], PROFILE_EDGES) - 1, px, minlength=len(PROFILE_EDGES))
    counts = np.bincount(np.digitize(rho[valid], PROFILE_EDGES) - 1, minlength=len(PROFILE_EDGES))
    n = len(PROFILE_EDGES) - 1
    with np.errstate(invalid="ignore", divide="ignore"):
        profile = sums[:n] / counts[:n] / centre if centre > 0 else np.full(n, np.nan)
    hist = np.histogram(grad, GRADIENT_EDGES)[0] / max(grad.size, 1)
    return FrameStats(values, tuple(float(v) for v in profile), tuple(float(v) for v in hist))


def area_downsample(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``image`` area-averaged to ``size`` (width, height), as the renderer and ``adt-shards``
    shrink (``cv2.INTER_AREA``); the same image where the size already matches."""
    if (image.shape[1], image.shape[0]) == tuple(size):
        return image
    return cv2.resize(image, tuple(size), interpolation=cv2.INTER_AREA)


def integer_factor(given: tuple[int, int], size: tuple[int, int]) -> int | None:
    """The integer area factor from ``given`` (width, height) down to ``size``, or None."""
    f = given[0] / size[0]
    if f < 1 or f != int(f) or given[1] != size[1] * int(f):
        return None
    return int(f)
