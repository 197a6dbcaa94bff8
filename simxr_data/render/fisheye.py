"""From tile renders to one camera's image: remap, range, shrink, background.

Stages (all per camera):

1. :func:`assemble` - remap the tile atlas through the plan's lookup table
   into the exact camera image: body luma over black and body coverage
   (anti-aliased at the silhouette); :func:`camera_range`
   gives the range along each pixel's ray (m) where depth images are wanted.
2. :func:`shrink` - area-average luma and coverage to the output size.
3. :func:`sample_background` - the environment's luma (a cube map) seen along every
   output pixel's ray (:func:`background_luma` applies its gain once per frame).
4. :func:`composite` - body over background in monochrome (ITU-R BT.601 luma; luma
   is linear in the colour, so blending and resampling commute with it).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..scene.cubemap import cube_lookup
from ..scene.description import Background
from .tiles import TilePlan


@dataclass(frozen=True, eq=False)
class CameraRender:
    """One camera: ``la`` [H, W, 2] uint8, the body's luma over black and its coverage
    (255 = body, anti-aliased at the silhouette)."""

    la: np.ndarray


def assemble(plan: TilePlan, atlas: np.ndarray) -> CameraRender:
    """Remap the tile atlas of luma and coverage (see :class:`~.tiles.TilePlan`) into the
    camera image."""
    la = cv2.remap(atlas, plan.map1, plan.map2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    return CameraRender(la)


def nearest_map(plan: TilePlan) -> np.ndarray:
    """Fixed-point nearest-neighbour version of a plan's map (for depth)."""
    return cv2.convertMaps(plan.map_x, plan.map_y, cv2.CV_16SC2, nninterpolation=True)[0]


def camera_range(plan: TilePlan, near: np.ndarray, z_atlas: np.ndarray) -> np.ndarray:
    """Range along each pixel's ray [H, W] float32 (m, 0 = no body) from the atlas of
    linear z-depth (``near`` from :func:`nearest_map`)."""
    z = cv2.remap(z_atlas, near, None, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT)
    return z * plan.range_factor


def shrink(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Area-average ``image`` to ``size`` (width, height) (the image itself if it has that size)."""
    if (image.shape[1], image.shape[0]) != tuple(size):
        image = cv2.resize(image, tuple(size), interpolation=cv2.INTER_AREA)
    return image


def background_luma(background: Background) -> np.ndarray:
    """The cube map's faces stacked into one atlas [6 (n + 2), n + 2] float32, gain applied
    (1 = white): what :func:`sample_background` looks up."""
    faces = background.faces
    return (faces * np.float32(background.gain)).reshape(-1, faces.shape[-1])


def sample_background(atlas: np.ndarray, yaw: float, rays_world: np.ndarray) -> np.ndarray:
    """Environment luma [h, w] float32 along world rays [3, h, w] (unit; planes x, y, z)
    from a cube map's atlas (:func:`background_luma`) turned by ``yaw`` (rad), looked up
    bilinearly (the faces' borders make that seamless; see :func:`cube_lookup`)."""
    mx, my = cube_lookup(rays_world, atlas.shape[1] - 2, yaw)
    return cv2.remap(atlas, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def composite(body: np.ndarray, coverage: np.ndarray, background: np.ndarray) -> np.ndarray:
    """Monochrome [h, w] float32: body luma (premultiplied by coverage) over the background luma."""
    return body + (1.0 - coverage) * background


def body_luma(la: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Premultiplied luma, body coverage and total coverage [h, w] float32 in [0, 1] of a
    luma-coverage image [h, w, 2] uint8 (luma and coverage of the body), or [h, w, 3] (the
    body's and a scene mesh's luma, the body's coverage, the scene's coverage: the total is
    the sum)."""
    f = la.astype(np.float32) * np.float32(1.0 / 255.0)
    body = np.ascontiguousarray(f[..., 1])
    if la.shape[-1] == 2:
        return np.ascontiguousarray(f[..., 0]), body, body
    return np.ascontiguousarray(f[..., 0]), body, np.minimum(body + f[..., 2], np.float32(1.0))
