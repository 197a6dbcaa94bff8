"""Field-of-view measures of a camera model: per-axis FOV, the valid-region outline.

Angles in radians; rays in the camera frame (x right, y down, z forward).
"""

from __future__ import annotations

import numpy as np

from .base import CameraModel


def valid_pixels_and_rays(camera: CameraModel, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit rays [..., 3] of ``pixels`` [..., 2] and whether each pixel is valid.

    Valid = inside the image, within the valid radius, and its ray within the
    maximum ray angle.
    """
    pixels = np.asarray(pixels, dtype=np.float64)
    rays = camera.unproject(pixels)
    ok = camera.pixel_valid(pixels) & (camera.ray_angle(rays) <= camera.max_ray_angle)
    return rays, ok & np.isfinite(rays).all(-1)


def image_rays(camera: CameraModel) -> tuple[np.ndarray, np.ndarray]:
    """Unit rays [h, w, 3] of every pixel centre of ``camera`` (the optical axis where the
    pixel is invalid) and the valid mask [h, w] (:func:`valid_pixels_and_rays`)."""
    u, v = np.meshgrid(np.arange(camera.width, dtype=np.float64), np.arange(camera.height, dtype=np.float64))
    rays, valid = valid_pixels_and_rays(camera, np.stack([u, v], -1))
    return np.where(valid[..., None], rays, [0.0, 0.0, 1.0]), valid


def axis_fov(camera: CameraModel, samples: int = 4001) -> tuple[float, float]:
    """(horizontal, vertical) field of view (rad) along the image row and column
    through the principal point, over the valid pixels."""
    cx, cy = camera.principal_point
    out = []
    for axis, (n, c) in enumerate(((camera.width, cy), (camera.height, cx))):
        t = np.linspace(-0.5, n - 0.5, samples)
        pix = np.stack((t, np.full_like(t, c)) if axis == 0 else (np.full_like(t, c), t), -1)
        rays, ok = valid_pixels_and_rays(camera, pix)
        if not ok.any():
            out.append(0.0)
            continue
        signed = np.sign(rays[ok, axis]) * camera.ray_angle(rays[ok])
        out.append(float(signed.max() - signed.min()))
    return out[0], out[1]


def outline_rays(camera: CameraModel, count: int = 160, steps: int = 200) -> np.ndarray:
    """Rays [count, 3] along the border of the valid image region, in order.

    Each is the furthest valid pixel on the segment from the principal point to
    a point of the image border.
    """
    w, h = camera.width - 0.5, camera.height - 0.5
    t = np.linspace(0.0, 4.0, count, endpoint=False)
    side, f = np.floor(t).astype(int), t - np.floor(t)
    border = _border(side, f, w, h)
    c = np.array(camera.principal_point)
    s = np.linspace(0.0, 1.0, steps)[:, None, None]
    pix = c + s * (border - c)  # [steps, count, 2]
    _, ok = valid_pixels_and_rays(camera, pix)
    last = steps - 1 - np.argmax(ok[::-1], axis=0)  # furthest valid step per border point
    return camera.unproject(pix[last, np.arange(count)])


def _border(side: np.ndarray, f: np.ndarray, w: float, h: float) -> np.ndarray:
    """Points on the image border, clockwise from the top-left corner."""
    x = np.choose(side, [-0.5 + f * (w + 0.5), np.full_like(f, w), w - f * (w + 0.5), np.full_like(f, -0.5)])
    y = np.choose(side, [np.full_like(f, -0.5), -0.5 + f * (h + 0.5), np.full_like(f, h), h - f * (h + 0.5)])
    return np.stack((x, y), -1)
