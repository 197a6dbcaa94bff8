"""Tile culling: the parts a tile can see, and the rectangle their pixels can cover.

The backend reads back only that rectangle; here the rest of the tile is read
too (straight from OpenGL) and must be empty, for parts in front of the
camera, parts behind it and a part whose triangles cross the near plane.
"""

from __future__ import annotations

import numpy as np
import trimesh

from simxr_data.render.backend import PyrenderBackend
from simxr_data.render.culling import footprint, hull_view, in_frustum, union

SIZE = (96, 64)
INTRINSICS = (60.0, 60.0, 47.5, 31.5)


def _scene() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices, faces and part ids: three small spheres in front (parts 0-2), one behind
    the camera (3), and a long slab through the camera's side, crossing the near plane (4)."""
    unit = trimesh.creation.icosphere(subdivisions=2)
    centres = [(-0.3, 0.1, 1.0), (0.2, -0.1, 0.6), (0.05, 0.2, 2.0), (0.0, 0.0, -0.5)]
    verts = [unit.vertices * 0.07 + c for c in centres]
    faces = [unit.faces + i * len(unit.vertices) for i in range(len(centres))]
    slab = trimesh.creation.box(extents=(0.1, 0.1, 1.6))
    verts.append(slab.vertices + (0.12, 0.05, 0.3))
    faces.append(slab.faces + len(centres) * len(unit.vertices))
    parts = np.concatenate([np.full(len(v), k) for k, v in enumerate(verts)])
    return np.concatenate(verts).astype(np.float32), np.concatenate(faces), parts


def _turn(yaw: float, pitch: float) -> np.ndarray:
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    return np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]]) @ np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])


def test_only_the_footprint_is_read_and_nothing_is_drawn_outside_it():
    """Against a backend that reads whole tiles (footprints off), over views all round."""
    verts, faces, parts = _scene()
    backends = [PyrenderBackend(faces, len(verts), SIZE, parts, resolve=4, resolve_in_gl=False) for _ in range(2)]
    cropping, whole = backends
    assert cropping.crop_align == 4
    whole.crop_align = 0  # read whole tiles, draw every part that meets the frustum
    colour = np.zeros((SIZE[1], SIZE[0], 2), np.uint8)
    full = np.zeros_like(colour)
    seen = cropped = blank = 0
    try:
        for backend in backends:
            backend.set_body(verts, np.full(len(verts), 0.8, np.float32))
            backend.render_into(np.eye(4), INTRINSICS, colour)  # the first draw uploads the mesh
        for yaw in np.linspace(-1.2, 1.2, 9):
            for pitch in (-0.4, 0.0, 0.4):
                T = np.eye(4)
                T[:3, :3] = _turn(yaw, pitch)
                assert whole.render_into(T, INTRINSICS, full) in ((0, 0, *SIZE), None)
                colour[:] = 77  # stale bytes: all must be overwritten
                rect = cropping.render_into(T, INTRINSICS, colour)
                np.testing.assert_array_equal(colour, full)
                covered = full[..., 1] > 0
                seen += covered.any()
                if rect is None:
                    assert not covered.any()
                    blank += 1
                    continue
                x0, y0, x1, y1 = rect
                assert all(v % 4 == 0 for v in rect) and 0 <= x0 < x1 <= SIZE[0] and 0 <= y0 < y1 <= SIZE[1]
                inside = np.zeros_like(covered)
                inside[y0:y1, x0:x1] = True
                assert not (covered & ~inside).any()
                cropped += (x1 - x0) * (y1 - y0) < SIZE[0] * SIZE[1]
    finally:
        for backend in backends:
            backend.close()
    assert seen >= 10 and cropped >= 5 and blank >= 1  # views that see something, crop, see nothing


def test_hull_view_culls_what_is_behind_or_beside_the_tile():
    rng = np.random.default_rng(0)
    cloud = rng.uniform(-0.05, 0.05, size=(3, 50)).astype(np.float32)
    edges = np.stack([np.arange(49), np.arange(1, 50)], axis=1)
    T = np.eye(4)
    ahead, behind, beside = cloud + [[0], [0], [1.0]], cloud + [[0], [0], [-1.0]], cloud + [[3.0], [0], [1.0]]
    shows, rect = hull_view(ahead.astype(np.float32), edges, T, SIZE, INTRINSICS, 0.005, 4)
    assert shows and rect is not None and rect != (0, 0, *SIZE)
    for cloud_away in (behind, beside):
        assert hull_view(cloud_away.astype(np.float32), edges, T, SIZE, INTRINSICS, 0.005)[0] is False
    # the same cloud by its bounding sphere: a looser rectangle holding the hull's
    c, r = ahead.mean(axis=1), float(np.linalg.norm(ahead - ahead.mean(axis=1, keepdims=True), axis=0).max())
    assert in_frustum(c[None], np.array([r]), SIZE, INTRINSICS, 0.005).all()
    s = footprint(c[None], np.array([r]), SIZE, INTRINSICS, 0.005, 4)
    assert union([s, rect]) == s and union([None, None]) is None
