"""What a pinhole tile can see of the body: parts in its frustum, and the pixels they can cover.

The body's parts are bounding spheres (centres [P, 3] in the tile's frame, m;
radii [P], m). A tile is a pinhole camera in the OpenCV frame (x right, y
down, z forward) of ``size`` (W, H) px with intrinsics (fx, fy, cx, cy) in px,
pixel centres at integers, origin top-left.

* :func:`in_frustum` - the parts whose sphere meets the tile's view frustum
  (the backend draws only those: on a CPU rasteriser geometry costs the same
  whether it lands on screen or not).
* :func:`footprint` - a pixel rectangle that holds every pixel those parts can
  cover. Nothing is drawn outside it, so only the rectangle needs reading back
  and shrinking: on a CPU rasteriser most of a tile is empty, and reading and
  shrinking it cost as much as a tenth of the rasterising.
* :func:`hull_view` - both, from a part's vertices instead of its sphere, for
  parts whose sphere reaches the near plane (the head's holds the headset's
  cameras, so by its sphere it would meet every tile); :func:`union` joins
  rectangles.

All tests are conservative: a part they reject draws no pixel, a rectangle
holds every pixel drawn (``tests/simxr_data/render/test_culling.py`` checks this against whole
tiles).
"""

from __future__ import annotations

import functools
import math

import numpy as np

Rect = tuple[int, int, int, int]  # x0, y0, x1, y1 (px, half-open, top-left origin)


@functools.lru_cache(maxsize=64)
def _tile_axes(size: tuple[int, int], intrinsics: tuple[float, float, float, float]) -> np.ndarray:
    """[7, 3] in the tile's frame: the unit inward normals of the frustum's four side planes
    (through the camera centre and the tile's outer pixel edges), then the z, x and y axes
    (read-only; tiles keep their intrinsics, so this is made once per tile)."""
    fx, fy, cx, cy = intrinsics
    W, H = size
    x0, x1 = (-0.5 - cx) / fx, (W - 0.5 - cx) / fx
    y0, y1 = (-0.5 - cy) / fy, (H - 0.5 - cy) / fy
    planes = np.array([[1.0, 0.0, -x0], [-1.0, 0.0, x1], [0.0, 1.0, -y0], [0.0, -1.0, y1]])
    axes = np.vstack([planes / np.linalg.norm(planes, axis=1, keepdims=True), np.eye(3)[[2, 0, 1]]])
    axes.flags.writeable = False
    return axes


def in_frustum(
    centres: np.ndarray,
    radii: np.ndarray,
    size: tuple[int, int],
    intrinsics: tuple[float, float, float, float],
    znear: float,
) -> np.ndarray:
    """[P] bool: whether each sphere meets the frustum (the four side planes through the
    tile's outer pixel edges, and the near plane ``znear``, m)."""
    planes = _tile_axes(tuple(size), tuple(intrinsics))[:4]
    return (planes @ centres.T >= -radii).all(axis=0) & (centres[:, 2] >= znear - radii)


def _pixel_rect(
    s_min: np.ndarray,
    s_max: np.ndarray,
    size: tuple[int, int],
    intrinsics: tuple[float, float, float, float],
    align: int,
) -> Rect | None:
    """The rectangle of pixel centres between the normalised image coordinates ``s_min``
    and ``s_max`` ((x/z, y/z) each), 1 px to spare, grown to multiples of ``align``
    and clamped to the tile (None if it misses the tile)."""
    W, H = size
    fx, fy, cx, cy = intrinsics
    u0, v0 = math.floor(fx * s_min[0] + cx) - 1, math.floor(fy * s_min[1] + cy) - 1
    u1, v1 = math.ceil(fx * s_max[0] + cx) + 2, math.ceil(fy * s_max[1] + cy) + 2
    x0, y0 = max(0, u0 // align * align), max(0, v0 // align * align)
    x1, y1 = min(W, -(-u1 // align) * align), min(H, -(-v1 // align) * align)
    if x0 >= x1 or y0 >= y1:
        return None
    return x0, y0, x1, y1


def footprint(
    centres: np.ndarray,
    radii: np.ndarray,
    size: tuple[int, int],
    intrinsics: tuple[float, float, float, float],
    znear: float,
    align: int = 1,
) -> Rect | None:
    """The smallest rectangle, grown outwards to multiples of ``align`` (which divides W
    and H) and clamped to the tile, that holds every pixel whose centre the spheres can
    project onto, with 1 px to spare; None if there are no spheres. A sphere that
    reaches the near plane (``znear``, m) could cover any pixel: the whole tile.

    Each sphere is bounded by its box [c - r, c + r]; over the box x / z and y / z take
    their extremes at corners."""
    if len(radii) == 0:
        return None
    if (centres[:, 2] - radii <= znear).any():
        return 0, 0, *size
    z_near, z_far = centres[:, 2] - radii, centres[:, 2] + radii
    lo, hi = centres[:, :2] - radii[:, None], centres[:, :2] + radii[:, None]
    s_min = np.minimum(lo / z_near[:, None], lo / z_far[:, None]).min(axis=0)  # (x/z, y/z)
    s_max = np.maximum(hi / z_near[:, None], hi / z_far[:, None]).max(axis=0)
    return _pixel_rect(s_min, s_max, size, intrinsics, align)


def hull_view(
    points: np.ndarray,
    edges: np.ndarray,
    T_world_tile: np.ndarray,
    size: tuple[int, int],
    intrinsics: tuple[float, float, float, float],
    znear: float,
    align: int = 1,
) -> tuple[bool, Rect | None]:
    """Whether the triangles between ``points`` [3, N] (world, m, float32; one column per
    point) may show in the tile of pose ``T_world_tile``, and their :func:`footprint`;
    ``edges`` [E, 2] are the triangles' edges (column indices into ``points``).

    They cannot show when every point lies outside one plane of the frustum. Otherwise
    the near plane clips them to polygons whose corners are the points in front of it
    and the crossings of the edges through it; all have z > 0, where the projection
    keeps polygons convex, so the corners' projections bound the pixels covered. The
    frustum's planes and the tile's axes are turned into the world
    (``n . R^T (p - t) = (R n) . p - (R n) . t``) so that all points are tested in one
    matrix product."""
    R, t = T_world_tile[:3, :3], T_world_tile[:3, 3]
    axes = _tile_axes(tuple(size), tuple(intrinsics)) @ R.T  # rows: side planes, z, x, y (world)
    values = axes.astype(np.float32) @ points
    values -= (axes @ t).astype(np.float32)[:, None]
    z, xy = values[4], values[5:]
    front = z > znear
    if not front.any() or not (values[:4] >= 0).any(axis=1).all():
        return False, None
    s = xy[:, front] / z[front]
    if not front.all():
        a, b = edges[:, 0], edges[:, 1]
        crossing = front[a] != front[b]
        a, b = a[crossing], b[crossing]
        w = (np.float32(znear) - z[a]) / (z[b] - z[a])  # where the edge meets the near plane
        s = np.concatenate([s, (xy[:, a] + w * (xy[:, b] - xy[:, a])) / np.float32(znear)], axis=1)
    return True, _pixel_rect(s.min(axis=1), s.max(axis=1), size, intrinsics, align)


def union(rects: list[Rect | None]) -> Rect | None:
    """The smallest rectangle holding all of ``rects`` (None entries hold nothing)."""
    rects = [r for r in rects if r is not None]
    if not rects:
        return None
    x0, y0, x1, y1 = zip(*rects)
    return min(x0), min(y0), max(x1), max(y1)
