"""Where the wearer stands in a scene: a seeded start position and heading whose path fits.

The motion keeps its own world (labels, headset and cameras stay where the motion puts them);
the scene is moved instead: turned by ``yaw`` about z around the motion's first pelvis point
on the floor and put down at ``start`` (:class:`~.model.ScenePlacement`).

A path fits when, at every :data:`FRAME_STEP`-th frame, the feet and the head stay clear of the
scene's geometry and the feet stand on its floor. The scene is voxelised once
(:class:`SceneGrid`: :data:`CELL_M` cells up to :data:`TOP_M` above the floor, from points
sampled on every triangle at a quarter-cell spacing): *obstacles* are scene points between
:data:`STEP_M` above the floor (what a foot steps over, and the floor itself) and the top,
grown sideways by :data:`CLEARANCE_M`; *floor* is where upward-facing faces lie at the floor's
level. A foot (ankles and toes) is blocked by an obstacle between the floor and 10 cm above
it, or by no floor under it; the head by an obstacle from 25 cm below it to 15 cm above it
(a shelf, a low ceiling, a door lintel); the pelvis by one anywhere between the floor and the
head (legs or trunk through a table). Up to :data:`MAX_ATTEMPTS` placements are drawn (start on a random floor
cell, heading uniform); the first that fits is used (``attempt`` > 0: the wearer was moved),
none: the sequence is skipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..skeleton import JOINT_INDEX
from .floor import upward_faces
from .model import SceneMesh, ScenePlacement

CELL_M = 0.05
TOP_M = 2.6
STEP_M = 0.1
CLEARANCE_M = 0.1
FRAME_STEP = 2
MAX_ATTEMPTS = 200
FEET = tuple(JOINT_INDEX[n] for n in ("L_Ankle", "R_Ankle", "L_Toe", "R_Toe"))
HEAD, PELVIS = JOINT_INDEX["Head"], JOINT_INDEX["Pelvis"]


@dataclass(frozen=True, eq=False)
class SceneGrid:
    """A scene voxelised for path checks (see the module doc): ``origin`` (x, y of cell
    [0, 0], m), ``counts`` [X, Y, Z + 1] obstacle cells below each level (cumulative along
    z, for range queries), ``floor`` [X, Y] bool, ``free_floor`` [K, 2] xy of floor cells
    with no obstacle up to 2 m (where a start is drawn)."""

    origin: np.ndarray
    counts: np.ndarray
    floor: np.ndarray
    free_floor: np.ndarray

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell indices of points [N, 2] (scene frame) and whether they lie on the grid."""
        ij = np.floor((xy - self.origin) / CELL_M).astype(np.int64)
        X, Y = self.floor.shape
        inside = (ij[:, 0] >= 0) & (ij[:, 0] < X) & (ij[:, 1] >= 0) & (ij[:, 1] < Y)
        return np.clip(ij[:, 0], 0, X - 1), np.clip(ij[:, 1], 0, Y - 1), inside

    def blocked(self, xy: np.ndarray, z0: np.ndarray, z1: np.ndarray) -> np.ndarray:
        """Whether an obstacle lies between heights z0 and z1 (m, above the floor) at points
        [N, 2]; points off the grid are blocked."""
        i, j, inside = self.cells(xy)
        nz = self.counts.shape[2] - 1
        k0 = np.clip(np.floor(z0 / CELL_M).astype(np.int64), 0, nz)
        k1 = np.clip(np.ceil(z1 / CELL_M).astype(np.int64), 0, nz)
        return ~inside | (self.counts[i, j, k1] - self.counts[i, j, k0] > 0)

    def on_floor(self, xy: np.ndarray) -> np.ndarray:
        i, j, inside = self.cells(xy)
        return inside & self.floor[i, j]


def sample_points(triangles: np.ndarray, spacing: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Points [N, 3] on triangles [F, 3, 3] about ``spacing`` apart (at least the centroid of
    each), and the triangle [N] each lies on."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    n = np.minimum(np.ceil(area / spacing**2).astype(np.int64), 10_000)
    tri = np.repeat(np.arange(len(triangles)), n)
    r1, r2 = rng.random(len(tri)), rng.random(len(tri))
    s = np.sqrt(r1)
    w = np.stack([1 - s, s * (1 - r2), s * r2], axis=1)  # uniform over each triangle
    points = np.einsum("nk,nkd->nd", w, triangles[tri])
    centroids = triangles.mean(axis=1)
    return np.concatenate([points, centroids]), np.concatenate([tri, np.arange(len(triangles))])


def scene_grid(scene: SceneMesh) -> SceneGrid:
    """Voxelise ``scene`` (deterministic: the sample points come from a fixed seed)."""
    triangles = scene.triangles()
    points, tri = sample_points(triangles, CELL_M / 4, np.random.default_rng(0))
    up, _ = upward_faces(triangles)
    lo = points[:, :2].min(axis=0) - 2 * CLEARANCE_M
    shape = tuple(np.ceil((points[:, :2].max(axis=0) + 2 * CLEARANCE_M - lo) / CELL_M).astype(int) + 1)
    nz = math.ceil(TOP_M / CELL_M)
    ij = np.floor((points[:, :2] - lo) / CELL_M).astype(np.int64)
    z = points[:, 2]
    occupied = np.zeros((*shape, nz), bool)
    sel = (z > STEP_M) & (z < TOP_M)
    occupied[ij[sel, 0], ij[sel, 1], np.floor(z[sel] / CELL_M).astype(np.int64)] = True
    r = math.ceil(CLEARANCE_M / CELL_M)
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    disc = (xx**2 + yy**2 <= r * r)[:, :, None]
    occupied = ndimage.binary_dilation(occupied, structure=disc)
    counts = np.zeros((*shape, nz + 1), np.int32)
    np.cumsum(occupied, axis=2, out=counts[:, :, 1:])
    floor = np.zeros(shape, bool)
    at_floor = up[tri] & (np.abs(z) <= 2 * CELL_M)
    floor[ij[at_floor, 0], ij[at_floor, 1]] = True
    floor = ndimage.binary_closing(floor, structure=np.ones((3, 3), bool))  # small gaps of a scan
    free = floor & (counts[:, :, int(2.0 / CELL_M)] == 0)
    fi, fj = np.nonzero(free)
    free_floor = lo + (np.stack([fi, fj], axis=1) + 0.5) * CELL_M
    return SceneGrid(lo, counts, floor, free_floor)


def path_fits(grid: SceneGrid, T_scene_world: np.ndarray, joints: np.ndarray) -> bool:
    """Whether joints [T, 24, 3] (motion world, z up from the floor) moved by ``T_scene_world``
    stay clear of the scene and on its floor (module doc)."""
    j = joints[::FRAME_STEP]
    R, t = T_scene_world[:2, :2], T_scene_world[:2, 3]
    xy = j[..., :2] @ R.T + t  # [T', 24, 2]
    z = j[..., 2]
    feet_xy, feet_z = xy[:, FEET].reshape(-1, 2), z[:, FEET].reshape(-1)
    if grid.blocked(feet_xy, np.zeros_like(feet_z), np.maximum(feet_z, 0.0) + 0.1).any():
        return False
    if not grid.on_floor(xy[:, FEET[:2]].reshape(-1, 2)).all():
        return False
    head_z = z[:, HEAD]
    if grid.blocked(xy[:, HEAD], head_z - 0.25, head_z + 0.15).any():
        return False
    return not grid.blocked(xy[:, PELVIS], np.zeros_like(head_z), head_z).any()


def place_wearer(
    scene: SceneMesh, grid: SceneGrid, joints: np.ndarray, rng: np.random.Generator
) -> ScenePlacement | None:
    """A placement of the motion with joints [T, 24, 3] (motion world) in ``scene`` whose path
    fits, drawn from ``rng`` (see the module doc); None if none of :data:`MAX_ATTEMPTS` does."""
    if not len(grid.free_floor):
        return None
    origin = (float(joints[0, PELVIS, 0]), float(joints[0, PELVIS, 1]))
    for attempt in range(MAX_ATTEMPTS):
        cell = grid.free_floor[int(rng.integers(len(grid.free_floor)))]
        start = cell + rng.uniform(-0.5, 0.5, 2) * CELL_M
        placement = ScenePlacement(
            scene.name, (float(start[0]), float(start[1])), float(rng.uniform(0.0, 2 * np.pi)), origin, attempt
        )
        if path_fits(grid, placement.T_scene_world(), joints):
            return placement
    return None
