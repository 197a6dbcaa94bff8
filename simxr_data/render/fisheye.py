"""From tile renders to one camera's image: remap, range, shrink, background.

Stages (all per camera):

1. :func:`assemble` - remap the tile atlas through the plan's lookup table
   into the exact camera image at the render size: body colour over black,
   body coverage in alpha (anti-aliased at the silhouette); :func:`camera_range`
   gives the range along each pixel's ray (m) where depth images are wanted.
2. :func:`shrink` - area-average colour and coverage to the output size.
3. :func:`sample_background` - the skybox seen along every output pixel's ray.
4. :func:`composite` - body over background, then monochrome (ITU-R BT.601 luma).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .scene import Background
from .tiles import TilePlan

LUMA = np.array([0.299, 0.587, 0.114], dtype=np.float32)


@dataclass(frozen=True, eq=False)
class CameraRender:
    """One camera at the render size: ``rgba`` [H, W, 4] uint8, the body's colour over
    black with its coverage in alpha (255 = body, anti-aliased at the silhouette)."""

    rgba: np.ndarray


def assemble(plan: TilePlan, atlas: np.ndarray) -> CameraRender:
    """Remap the RGBA tile atlas (see :class:`~.tiles.TilePlan`) into the camera image."""
    rgba = cv2.remap(atlas, plan.map1, plan.map2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    return CameraRender(rgba)


def nearest_map(plan: TilePlan) -> np.ndarray:
    """Fixed-point nearest-neighbour version of a plan's map (for depth)."""
    return cv2.convertMaps(plan.map_x, plan.map_y, cv2.CV_16SC2, nninterpolation=True)[0]


def camera_range(plan: TilePlan, near: np.ndarray, z_atlas: np.ndarray) -> np.ndarray:
    """Range along each pixel's ray [H, W] float32 (m, 0 = no body) from the atlas of
    linear z-depth (``near`` from :func:`nearest_map`)."""
    z = cv2.remap(z_atlas, near, None, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT)
    return z * plan.range_factor


def shrink(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Area-average ``image`` to ``size`` (width, height) as float32 in [0, 1]."""
    if (image.shape[1], image.shape[0]) != tuple(size):
        image = cv2.resize(image, tuple(size), interpolation=cv2.INTER_AREA)
    return image.astype(np.float32) * np.float32(1.0 / 255.0)


def sample_background(background: Background, rays_world: np.ndarray) -> np.ndarray:
    """Background colour [h, w, 3] float32 in [0, 1] along world rays [h, w, 3] (unit)."""
    img = background.image
    H, W = img.shape[:2]
    lon = np.arctan2(rays_world[..., 1], rays_world[..., 0]) - background.yaw
    lat = np.arcsin(np.clip(rays_world[..., 2], -1.0, 1.0))
    mx = (np.mod(lon + np.pi, 2 * np.pi) / (2 * np.pi) * W - 0.5).astype(np.float32)
    my = ((np.pi / 2 - lat) / np.pi * H - 0.5).astype(np.float32)
    out = cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    return out.astype(np.float32) * np.float32(background.gain / 255.0)


def composite(body: np.ndarray, coverage: np.ndarray, background: np.ndarray) -> np.ndarray:
    """Monochrome [h, w] float32: body colour (premultiplied by coverage) over the background."""
    rgb = body + (1.0 - coverage)[..., None] * background
    return rgb @ LUMA
