"""The floor of a scene: the level with the largest horizontal, upward-facing area near its lowest point.

A scan's lowest vertices are rarely its floor (stray points, the underside of a slab, a
basement stair), and its largest horizontal area need not be either (a big table top in a
small room); what users mean by "the floor" is the level near the bottom that most of the
upward-facing area shares. So: faces whose normal is within :data:`MAX_TILT_DEG` of +z,
their area binned by height in :data:`BIN_M` bins over the lowest :data:`SEARCH_M` of the
scene, the bin with the most area (with its neighbours) wins, and its height is the
area-weighted mean of its faces' centroids.
"""

from __future__ import annotations

import numpy as np

MAX_TILT_DEG = 10.0
BIN_M = 0.02
SEARCH_M = 1.0
MIN_FLOOR_AREA_M2 = 0.5


def face_areas_normals(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Areas [F] (m^2) and unit normals [F, 3] (counter-clockwise winding) of triangles [F, 3, 3]."""
    cross = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    norm = np.linalg.norm(cross, axis=1)
    return 0.5 * norm, cross / np.maximum(norm, 1e-300)[:, None]


def upward_faces(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which triangles face up (within :data:`MAX_TILT_DEG`), and every triangle's area."""
    area, normal = face_areas_normals(triangles)
    return normal[:, 2] >= np.cos(np.radians(MAX_TILT_DEG)), area


def find_floor(triangles: np.ndarray) -> tuple[float | None, float]:
    """The floor's height (m; None: none found) and its area (m^2; with None, the least area
    that would have counted) of triangles [F, 3, 3] in a z-up frame."""
    up, area = upward_faces(triangles)
    z = triangles[:, :, 2].mean(axis=1)
    low = float(triangles[:, :, 2].min())
    sel = up & (z <= low + SEARCH_M) & (area > 0)
    if not sel.any():
        return None, MIN_FLOOR_AREA_M2
    bins = np.floor((z[sel] - low) / BIN_M).astype(np.int64)
    per_bin = np.bincount(bins, weights=area[sel], minlength=int(SEARCH_M / BIN_M) + 2)
    smooth = np.convolve(per_bin, np.ones(3), mode="same")
    best = int(np.argmax(smooth))
    if smooth[best] < MIN_FLOOR_AREA_M2:
        return None, MIN_FLOOR_AREA_M2
    near = np.abs(bins - best) <= 1
    weights = area[sel][near]
    return float(np.average(z[sel][near], weights=weights)), float(weights.sum())
