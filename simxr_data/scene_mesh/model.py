"""Plain data of a user's scene mesh and of the wearer's place in it.

Scene frame: z up, metres, the floor at z = 0 (what :func:`~.loading.load_scene_mesh`
makes of the file's own axes and units). Colours are linear RGB in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class ScenePart:
    """One material's triangles.

    Attributes:
        vertices: [V, 3] float32, scene frame (m).
        faces: [F, 3] int32 indices into ``vertices``.
        normals: [V, 3] float32 unit vertex normals.
        colours: [V, 3] float32 linear RGB albedo (vertex colours times the material's colour).
        uv: [V, 2] float32 texture coordinates (OpenGL's: v = 0 at the image's bottom row), or None.
        texture: [H, W, 3] uint8 image in *linear* RGB (converted from sRGB on loading), or None.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    colours: np.ndarray
    uv: np.ndarray | None = None
    texture: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class SceneMesh:
    """A whole scene: its parts in the scene frame and how the file was read.

    Attributes:
        name: the file's name.
        parts: one :class:`ScenePart` per material.
        units: the file's units ("m", "cm", "mm", "in", "ft") and ``scale`` (m per file unit).
        up: the file's up axis ("x", "y", "z", "-x", "-y", "-z").
        floor: the floor's height in the file's coordinates (along ``up``, file units).
        floor_area: horizontal, upward-facing area (m^2) at the floor's level.
    """

    name: str
    parts: tuple[ScenePart, ...]
    units: str
    scale: float
    up: str
    floor: float
    floor_area: float

    @property
    def num_faces(self) -> int:
        return sum(len(p.faces) for p in self.parts)

    @property
    def num_vertices(self) -> int:
        return sum(len(p.vertices) for p in self.parts)

    def bounds(self) -> np.ndarray:
        """[2, 3] lowest and highest corner (scene frame, m)."""
        v = np.concatenate([p.vertices for p in self.parts])
        return np.stack([v.min(axis=0), v.max(axis=0)])

    def triangles(self) -> np.ndarray:
        """[F, 3, 3] float64 corners of every triangle (scene frame, m)."""
        return np.concatenate([p.vertices[p.faces].astype(np.float64) for p in self.parts])


@dataclass(frozen=True)
class ScenePlacement:
    """Where one sequence's wearer stands in its scene: the motion's world turned by ``yaw``
    (rad, about z) around its first frame's pelvis on the floor, ``origin`` (world x, y, m),
    and moved to ``start`` (scene x, y, m). ``attempt`` is the index of the accepted draw
    (0: the first draw fitted; more: the wearer was moved)."""

    scene: str
    start: tuple[float, float]
    yaw: float
    origin: tuple[float, float]
    attempt: int = 0

    def T_scene_world(self) -> np.ndarray:
        """4x4: motion world -> scene frame."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:2, 3] = np.asarray(self.start) - T[:2, :2] @ np.asarray(self.origin)
        return T

    def T_world_scene(self) -> np.ndarray:
        """4x4: scene frame -> motion world (where the renderer draws the scene)."""
        return np.linalg.inv(self.T_scene_world())
