"""A scene's level of detail: its triangles cut to a budget by quadric edge collapse.

A headset's SLAM cameras record 640x480 and the datasets keep 160x120 or so, so a
scanned room of hundreds of thousands of triangles puts several triangles on every
output pixel, and a software rasteriser pays for each of them whether it shows or not.
:func:`simplify_scene` collapses edges (Garland and Heckbert's quadric error metric,
through the ``fast-simplification`` package) until the scene holds at most the budget,
each material's part cut in proportion to its share of the triangles. Flat walls and
floors lose nearly nothing; fine relief and per-vertex colour detail are what go.

The attributes of a vertex that survives come from the vertices collapsed into it:
colours and normals are their mean (normals renormalised), texture coordinates the
survivor's own (a mean would smear across a texture seam).
"""

from __future__ import annotations

import fast_simplification
import numpy as np

from .model import SceneMesh, ScenePart

MIN_PART_FACES = 12  # a part is never cut below this (a box)


def _merge(values: np.ndarray, mapping: np.ndarray, count: int) -> np.ndarray:
    """The mean of ``values`` [V, k] over the old vertices each new one (``mapping`` [V] ->
    [0, count)) took in."""
    sums = np.zeros((count, values.shape[1]), np.float64)
    np.add.at(sums, mapping, values)
    n = np.bincount(mapping, minlength=count).astype(np.float64)
    return sums / np.maximum(n, 1.0)[:, None]


def simplify_part(part: ScenePart, target_faces: int) -> ScenePart:
    """``part`` with at most about ``target_faces`` triangles (unchanged if it has no more)."""
    if len(part.faces) <= target_faces:
        return part
    points = part.vertices.astype(np.float64)
    faces = part.faces.astype(np.int64)
    _, _, collapses = fast_simplification.simplify(points, faces, target_count=target_faces, return_collapses=True)
    new_points, new_faces, mapping = fast_simplification.replay_simplification(points, faces, collapses)
    count = len(new_points)
    mapping = np.asarray(mapping, np.int64)
    normals = _merge(part.normals.astype(np.float64), mapping, count)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    colours = _merge(part.colours.astype(np.float64), mapping, count)
    uv = None
    if part.uv is not None:
        survivor = np.zeros(count, np.int64)  # the first old vertex of each new one
        taken, first = np.unique(mapping, return_index=True)
        survivor[taken] = first
        uv = part.uv[survivor]
    return ScenePart(
        vertices=new_points.astype(np.float32),
        faces=np.asarray(new_faces, np.int32),
        normals=normals.astype(np.float32),
        colours=colours.astype(np.float32),
        uv=None if uv is None else np.ascontiguousarray(uv, np.float32),
        texture=part.texture,
    )


def simplify_scene(scene: SceneMesh, max_faces: int) -> SceneMesh:
    """``scene`` with at most about ``max_faces`` triangles (module doc); itself if it has no
    more, or if ``max_faces`` is 0 (no limit)."""
    total = scene.num_faces
    if max_faces <= 0 or total <= max_faces:
        return scene
    parts = tuple(simplify_part(p, max(MIN_PART_FACES, int(len(p.faces) * max_faces / total))) for p in scene.parts)
    return SceneMesh(scene.name, parts, scene.units, scene.scale, scene.up, scene.floor, scene.floor_area)
