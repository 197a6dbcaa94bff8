"""Backgrounds: equirectangular images for the skybox around the wearer.

* :func:`procedural_background` - no download needed: a sky/ground gradient
  with a random horizon, a perspective floor pattern, random blocks standing
  on the horizon (walls, furniture, buildings) and smooth noise, drawn from a
  seed (the image is re-made from its recorded seed).
* :class:`PhotoBackgrounds` - user photos (``--backgrounds DIR``), each
  stretched over the sphere as an equirectangular panorama.

Both give luma panoramas, [H, W] float32 in [0, 1] (ITU-R BT.601 luma of linear
RGB; W = 2 H; see :class:`~simxr_data.render.scene.Background`): the cameras
are monochrome, so a background is drawn (or a photo converted) in luma once,
not in colour for every frame.
"""

from __future__ import annotations

import functools
from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError
from ..randomness import rng_for
from .colour import luma, random_colour

SIZE = (256, 128)  # (width, height) of procedural backgrounds
PHOTO_SIZE = (1024, 512)
PHOTO_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".webp", ".tif", ".tiff")


@functools.lru_cache(maxsize=4)
def _grid(size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Latitude per row, longitude per column, cos and sin of the longitudes (float32)."""
    W, H = size
    lat = ((0.5 - (np.arange(H) + 0.5) / H) * np.pi).astype(np.float32)  # +pi/2 .. -pi/2
    lon = ((np.arange(W) + 0.5) / W * 2 * np.pi - np.pi).astype(np.float32)
    return lat, lon, np.cos(lon), np.sin(lon)


def procedural_background(seed: int, size: tuple[int, int] = SIZE) -> np.ndarray:
    """A random room-or-outdoors-like luma panorama [H, W] float32 in [0, 1] from ``seed``
    (colours are drawn in RGB and drawn with their luma)."""
    rng = rng_for(seed, "procedural-background")
    W, H = size
    lat, lon, cos_lon, sin_lon = _grid((W, H))
    sky, sky2, ground, floor2 = (np.float32(luma(random_colour(rng))) for _ in range(4))
    horizon = float(rng.uniform(-0.25, 0.25))
    row_h = int(np.searchsorted(-lat, -horizon))  # first row below the horizon
    img = np.empty((H, W), np.float32)
    up = np.clip((lat[:row_h] - horizon) / (np.pi / 2 - horizon), 0, 1)[:, None]
    img[:row_h] = sky + up * (sky2 - sky)
    # floor: a checker on the plane below the eye, seen in perspective, fading with distance
    depth = 1.0 / np.tan(np.clip(horizon - lat[row_h:], 0.02, None))  # per row, eye height = 1
    tile = float(rng.uniform(0.3, 1.5))
    d = (depth / np.float32(tile))[:, None]
    checker = (np.floor(d * cos_lon).astype(np.int32) + np.floor(d * sin_lon).astype(np.int32)) & 1
    fade = (0.6 * np.exp(-depth / 8.0))[:, None] * checker
    img[row_h:] = ground + fade * (floor2 - ground)
    # blocks standing on the horizon: lon/lat rectangles (walls, furniture, buildings)
    for _ in range(int(rng.integers(2, 9))):
        centre, width = rng.uniform(-np.pi, np.pi), rng.uniform(0.1, 1.2)
        top, bottom = horizon + rng.uniform(0.05, 1.0), horizon - rng.uniform(0.0, 0.3)
        colour = np.float32(luma(random_colour(rng)))
        rows = np.flatnonzero((lat < top) & (lat > bottom))
        d = np.mod(lon - centre + np.pi, 2 * np.pi) - np.pi
        cols = np.flatnonzero(np.abs(d) < width / 2)
        if rows.size and cols.size:
            shade = (0.7 + 0.3 * np.cos(d[cols] / width * np.pi))[None, :]
            img[rows[0] : rows[-1] + 1, cols] = colour * shade
    # smooth noise
    grid = rng.uniform(-1, 1, size=(int(rng.integers(3, 9)), int(rng.integers(6, 17)))).astype(np.float32)
    img += np.float32(rng.uniform(0.0, 0.25)) * _smooth(grid, (W, H))
    return np.clip(img, 0.0, 1.0, out=img)


def _smooth(grid: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """A few random cells [h, w] interpolated smoothly over ``size`` (width, height):
    bicubic to a quarter of the size, then bilinear (the cells are at least 16 px wide;
    the same look as bicubic all the way, at a tenth of the cost)."""
    quarter = (max(size[0] // 4, grid.shape[1]), max(size[1] // 4, grid.shape[0]))
    coarse = cv2.resize(grid, quarter, interpolation=cv2.INTER_CUBIC)
    return cv2.resize(coarse, size, interpolation=cv2.INTER_LINEAR)


def list_photos(folder: str | Path) -> tuple[Path, ...]:
    """Image files directly in ``folder`` (sorted); an InputError if there are none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(folder, "--backgrounds must be a folder of images")
    files = tuple(sorted(p for p in folder.iterdir() if p.suffix.lower() in PHOTO_SUFFIXES))
    if not files:
        raise InputError(folder, f"no images ({', '.join(PHOTO_SUFFIXES)}) in the backgrounds folder")
    return files


@functools.lru_cache(maxsize=64)
def load_photo(path: Path) -> np.ndarray:
    """A photo as an equirectangular luma background [H, W] float32 in [0, 1] (its pixel
    values taken as linear RGB)."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(path, "cannot read this image (unsupported or corrupt)")
    img = cv2.resize(img, PHOTO_SIZE, interpolation=cv2.INTER_AREA).astype(np.float32) * np.float32(1 / 255)
    img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    img.flags.writeable = False  # shared by every frame that draws this photo
    return img
