"""Backgrounds: cube maps of luma for the environment at infinity around the wearer.

A background is six square faces of luma (:class:`~simxr_data.scene.description.Background`),
each made by evaluating a function of the *direction* at every face pixel, so
nothing depends on a parametrisation of the sphere and there is no singular
point (an equirectangular image drawn in latitude and longitude pinches into a
pinwheel at its poles). The faces carry a one-pixel border that continues the
neighbouring faces, so bilinear sampling is seamless across face edges.

* :func:`procedural_background` - no download needed: a sky/ground gradient
  with a random horizon, a checker floor seen in perspective, random blocks on
  the horizon and smooth 3D noise, drawn from a seed (re-made from its recorded seed).
* :func:`load_photo` - user images (``--backgrounds DIR``): an equirectangular
  panorama (a 2:1 image, or any ``.hdr`` / ``.exr``) is projected by longitude and
  latitude; any other photo is taken as a pinhole picture with a 90 degree
  horizontal field of view and put on the four side faces (every other one
  mirrored, so neighbours meet at their edges), its top and bottom rows
  continued over the rest of the sphere.

Luma is ITU-R BT.601 of linear RGB in [0, 1] (the cameras are monochrome):
photos' pixel values are taken as linear; high dynamic range images are scaled
so that their 99th percentile is 1, then clipped.

The cube convention is :mod:`simxr_data.scene.cubemap`'s.
"""

from __future__ import annotations

import functools
from pathlib import Path

import cv2
import numpy as np
import OpenEXR

from ..errors import InputError
from ..randomness import rng_for
from ..scene.cubemap import cube_directions, cube_lookup
from ..scene.lookup import lookup
from .colour import luma, random_colour
from .noise import value_noise_3d

CUBE_SIZE = 48  # face size (px) of procedural backgrounds: 1.9 degrees a pixel, what the renderer samples
PHOTO_CUBE_SIZE = 128  # face size of user images (made once per image)
NOISE_CUBE_SIZE = 16  # face size of the smooth noise's cube (its cells span several of its pixels)
PHOTO_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".webp", ".tif", ".tiff", ".hdr", ".exr")
HDR_SUFFIXES = (".hdr", ".exr")
MAX_PHOTO_WIDTH = 2048


@functools.lru_cache(maxsize=8)
def _sphere_coords(n: int) -> tuple[np.ndarray, ...]:
    """Latitude, longitude and the longitude's cosine and sine (float32) of every pixel of
    :func:`cube_directions` ``(n)``."""
    d = cube_directions(n)
    lon = np.arctan2(d[..., 1], d[..., 0])
    return np.arcsin(np.clip(d[..., 2], -1.0, 1.0)), lon, np.cos(lon), np.sin(lon)


def procedural_background(seed: int, n: int = CUBE_SIZE) -> np.ndarray:
    """A random room-or-outdoors-like luma cube map [6, n + 2, n + 2] float32 in [0, 1]
    from ``seed`` (colours are drawn in RGB and drawn with their luma)."""
    rng = rng_for(seed, "procedural-background")
    lat, lon, cos_lon, sin_lon = _sphere_coords(n)
    f32 = np.float32
    sky, sky2, ground, floor2 = (f32(luma(random_colour(rng))) for _ in range(4))
    horizon = f32(rng.uniform(-0.25, 0.25))
    above = lat >= horizon
    up = np.clip((lat - horizon) * f32(1.0 / (np.pi / 2 - horizon)), 0, 1)
    # floor: a checker on the plane below the eye (eye height 1), seen in perspective
    depth = f32(1.0) / np.tan(np.clip(horizon - lat, f32(0.02), f32(np.pi / 2)))
    tile = f32(1.0 / rng.uniform(0.3, 1.5))
    ox, oy = (f32(v) for v in rng.uniform(0.0, 1.0, size=2))
    d = depth * tile
    checker = ((np.floor(d * cos_lon + ox).astype(np.int32) + np.floor(d * sin_lon + oy).astype(np.int32)) & 1).astype(
        f32
    )
    floor = ground + (f32(0.6) * np.exp(-depth * f32(1 / 8.0)) * checker) * (floor2 - ground)
    img = np.where(above, sky + up * (sky2 - sky), floor)
    # blocks standing on the horizon: rectangles in longitude and latitude (walls, furniture, buildings)
    for _ in range(int(rng.integers(2, 9))):
        centre, width = rng.uniform(-np.pi, np.pi), rng.uniform(0.1, 1.2)
        top, bottom = horizon + rng.uniform(0.05, 1.0), horizon - rng.uniform(0.0, 0.3)
        colour = f32(luma(random_colour(rng)))
        rows = (lat < top) & (lat > bottom)
        off = np.mod(lon[rows] - f32(centre) + f32(np.pi), f32(2 * np.pi)) - f32(np.pi)
        inside = np.abs(off) < width / 2
        block = img[rows]
        block[inside] = colour * (f32(0.7) + f32(0.3) * np.cos(off[inside] * f32(np.pi / width)))
        img[rows] = block
    # smooth noise over the sphere: 3D noise of the direction, made on a coarse cube and looked up
    freq = f32(rng.uniform(1.5, 4.0))
    strength = f32(rng.uniform(0.0, 0.25))
    c = cube_directions(NOISE_CUBE_SIZE)
    coarse = value_noise_3d(c[..., 0] * freq, c[..., 1] * freq, c[..., 2] * freq, int(rng.integers(0, 2**31 - 1)))
    mx, my = _noise_lookup(n)
    noise = cv2.remap(coarse.reshape(-1, NOISE_CUBE_SIZE + 2), mx, my, cv2.INTER_LINEAR).reshape(img.shape)
    img += strength * (f32(2.0) * noise - f32(1.0))
    return np.clip(img, 0.0, 1.0, out=img)


@functools.lru_cache(maxsize=8)
def _noise_lookup(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Where every pixel of :func:`cube_directions` ``(n)`` falls in the noise's coarse cube."""
    rays = np.ascontiguousarray(np.moveaxis(cube_directions(n), -1, 0).reshape(3, -1, n + 2))
    return cube_lookup(rays, NOISE_CUBE_SIZE)


def list_photos(folder: str | Path) -> tuple[Path, ...]:
    """Image files directly in ``folder`` (sorted); an InputError if there are none."""
    return image_files(folder, PHOTO_SUFFIXES, "backgrounds")


def image_files(folder: str | Path, suffixes: tuple[str, ...], option: str) -> tuple[Path, ...]:
    """The files directly in ``folder`` with one of ``suffixes`` (sorted); an InputError naming
    ``--option`` if ``folder`` is no folder, or has none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(folder, f"--{option} must be a folder of images")
    files = tuple(sorted(p for p in folder.iterdir() if p.suffix.lower() in suffixes))
    if not files:
        raise InputError(folder, f"no images ({', '.join(suffixes)}) in the {option} folder")
    return files


def read_luma(path: Path) -> np.ndarray:
    """An image file as luma [H, W] float32 in [0, 1]: 8/16-bit images scaled to [0, 1]
    (values taken as linear), ``.hdr`` / ``.exr`` scaled so that their 99th percentile is 1."""
    suffix = path.suffix.lower()
    if suffix == ".exr":
        img = _read_exr(path)
    else:
        img = cv2.imread(str(path), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_COLOR)
        if img is None:
            raise InputError(path, "cannot read this image (unsupported or corrupt)")
        if img.dtype == np.uint8:
            img = img.astype(np.float32) * np.float32(1 / 255)
        elif img.dtype == np.uint16:
            img = img.astype(np.float32) * np.float32(1 / 65535)
        img = cv2.cvtColor(img.astype(np.float32), cv2.COLOR_BGR2GRAY)
    if not np.isfinite(img).all():
        raise InputError(path, "the image has NaN or infinite pixels")
    if suffix in HDR_SUFFIXES:
        img = img / np.float32(max(float(np.percentile(img, 99)), 1e-6))
    if img.shape[1] > MAX_PHOTO_WIDTH:
        size = (MAX_PHOTO_WIDTH, max(1, round(img.shape[0] * MAX_PHOTO_WIDTH / img.shape[1])))
        img = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
    return np.clip(img, 0.0, 1.0).astype(np.float32)


def _read_exr(path: Path) -> np.ndarray:
    """Luma of an OpenEXR file's RGB (or Y) channels, through the OpenEXR package."""
    try:
        with OpenEXR.File(str(path)) as f:
            channels = {name: np.asarray(c.pixels, np.float32) for name, c in f.channels().items()}
    except Exception as exc:  # noqa: BLE001 - OpenEXR raises plain exceptions for every kind of bad file
        raise InputError(path, f"cannot read this OpenEXR image ({exc})") from None
    if "RGB" in channels:
        return channels["RGB"][..., :3] @ np.asarray([0.299, 0.587, 0.114], np.float32)
    if "Y" in channels:
        return channels["Y"]
    raise InputError(path, f"no RGB or Y channels in this OpenEXR image (it has {', '.join(channels)})")


def is_panorama(path: Path, shape: tuple[int, int]) -> bool:
    """Whether an image is an equirectangular panorama: high dynamic range, or 2:1 within 2 %."""
    h, w = shape
    return path.suffix.lower() in HDR_SUFFIXES or abs(w / h - 2.0) <= 0.04


@functools.lru_cache(maxsize=64)
def load_photo(path: Path, flip: bool = False, n: int = PHOTO_CUBE_SIZE) -> np.ndarray:
    """A user image (mirrored left-right if ``flip``) as a luma cube map [6, n + 2, n + 2]
    float32 (see module doc)."""
    img = read_luma(path)
    if flip:
        img = np.ascontiguousarray(img[:, ::-1])
    d = cube_directions(n)
    if is_panorama(path, img.shape):
        faces = _panorama_faces(img, d)
    else:
        faces = _photo_faces(img, d)
    faces.flags.writeable = False  # shared by every frame that draws this photo
    return faces


def _panorama_faces(img: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Equirectangular ``img`` [H, W] (column 0 at longitude -pi, rows from +pi/2 down)
    looked up along directions ``d`` [..., 3]."""
    H, W = img.shape
    lon = np.arctan2(d[..., 1], d[..., 0])
    lat = np.arcsin(np.clip(d[..., 2], -1.0, 1.0))
    mx = ((lon + np.pi) / (2 * np.pi) * W - 0.5) % W
    my = np.clip((np.pi / 2 - lat) / np.pi * H - 0.5, 0, H - 1)
    twice = np.concatenate([img, img[:, :1]], axis=1)  # the seam column, for the last one's neighbour
    return lookup(twice, mx, my)


def _photo_faces(img: np.ndarray, d: np.ndarray) -> np.ndarray:
    """A pinhole photo ``img`` [H, W] (90 degree horizontal field of view) on the four side
    faces, looked up along directions ``d`` [..., 3] (see module doc)."""
    H, W = img.shape
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    on_x = np.abs(x) >= np.abs(y)
    major = np.where(on_x, np.abs(x), np.abs(y))
    # the horizontal coordinate increasing counter-clockwise seen from above, in [-1, 1] on each side face
    h = np.where(on_x, np.where(x > 0, y, -y), np.where(y > 0, -x, x)) / major
    k = np.where(on_x, np.where(x > 0, 0, 2), np.where(y > 0, 1, 3))  # side faces in counter-clockwise order
    col = np.where(k % 2 == 0, (1.0 - h) / 2.0, (1.0 + h) / 2.0)  # every other face mirrored
    mx = col * W - 0.5
    my = H / 2.0 - (z / major) * W / 2.0 - 0.5
    return lookup(img, mx, my, cv2.BORDER_REPLICATE)
