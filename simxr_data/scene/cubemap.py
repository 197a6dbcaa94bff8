"""Cube maps: six square faces of an image of every direction, and where a ray falls in them.

Cube convention (world frame, z up): faces +x, -x, +y, -y, +z, -z; on a face
with major axis ``a`` the pixel at (u, v) in [-1, 1]^2 looks along
``sign * e_a + u e_b + v e_c`` with (b, c) = (y, z) for the x faces, (x, z)
for the y faces and (x, y) for the z faces; rows follow v, columns u.

Each face is stored with a one-pixel border that continues its neighbours
(the border pixels look along directions just beyond the face's edge), so
bilinear lookups are seamless across edges; the faces are stacked into one
atlas [6 (n + 2), n + 2] for ``cv2.remap``.
"""

from __future__ import annotations

import functools

import numpy as np

_TANGENTS = {0: (1, 2), 1: (0, 2), 2: (0, 1)}  # major axis -> (b, c)


@functools.lru_cache(maxsize=8)
def cube_directions(n: int) -> np.ndarray:
    """Unit directions [6, n + 2, n + 2, 3] float32 of every face pixel of a cube map with
    faces of ``n`` px and a one-pixel border (see module doc)."""
    t = ((np.arange(n + 2) - 1) + 0.5) * 2.0 / n - 1.0
    v, u = np.meshgrid(t, t, indexing="ij")
    out = np.empty((6, n + 2, n + 2, 3))
    for f in range(6):
        axis, sign = f // 2, 1.0 - 2.0 * (f % 2)
        b, c = _TANGENTS[axis]
        out[f, ..., axis], out[f, ..., b], out[f, ..., c] = sign, u, v
    out /= np.linalg.norm(out, axis=-1, keepdims=True)
    out = out.astype(np.float32)
    out.flags.writeable = False
    return out


def cube_lookup(rays: np.ndarray, n: int, yaw: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Where rays [3, h, w] (unit, world) fall in a cube map's atlas of faces of ``n`` px
    (:func:`background_luma`) turned by ``yaw`` (rad): column and row maps [h, w] float32
    for ``cv2.remap``. Each ray picks the face of its largest component."""
    f32 = np.float32
    c, s = f32(np.cos(yaw)), f32(np.sin(yaw))
    x0, y0, z = rays
    x, y = c * x0 + s * y0, c * y0 - s * x0  # the ray in the background's own frame
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    on_x = (ax >= ay) & (ax >= az)
    on_z = ~on_x & (az >= ay)
    on_y = ~on_x & ~on_z
    half = f32(n / 2)
    scale = half / np.maximum(np.maximum(ax, ay), az)
    mx = np.where(on_x, y, x) * scale + (half + f32(0.5))
    face = (on_x & (x < 0)).astype(f32)
    face += on_y * (f32(2.0) + (y < 0))
    face += on_z * (f32(4.0) + (z < 0))
    my = np.where(on_z, y, z) * scale + (half + f32(0.5)) + face * f32(n + 2)
    return mx, my
