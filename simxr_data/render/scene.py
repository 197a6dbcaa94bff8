"""What one frame shows, as plain data: the body, its lights, the background, the cameras.

Nothing here knows about pyrender; :mod:`.backend` draws it. World frame
(Z up, metres); colours linear RGB in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

LIGHT_KINDS = ("directional", "point", "spot")


@dataclass(frozen=True)
class Light:
    """One light.

    Attributes:
        kind: "directional", "point" or "spot".
        colour: linear RGB of the light, max component 1.
        intensity: irradiance at normal incidence relative to a unit white light
            (point and spot lights: at 1 m; they fall off as 1/d^2).
        direction: unit vector the light travels along (directional, spot), world.
        position: world position (m) of point and spot lights.
        cone: (inner, outer) half angles (rad) of a spot light's cone.
    """

    kind: str
    colour: tuple[float, float, float]
    intensity: float
    direction: tuple[float, float, float] = (0.0, 0.0, -1.0)
    position: tuple[float, float, float] = (0.0, 0.0, 3.0)
    cone: tuple[float, float] = (0.4, 0.6)

    def __post_init__(self) -> None:
        if self.kind not in LIGHT_KINDS:
            raise ValueError(f"unknown light kind {self.kind!r}; known: {LIGHT_KINDS}")

    def moved(self, offset: np.ndarray) -> Light:
        """The same light translated by ``offset`` (m)."""
        p = tuple(float(a + b) for a, b in zip(self.position, offset))
        return Light(self.kind, self.colour, self.intensity, self.direction, p, self.cone)


@dataclass(frozen=True, eq=False)
class Background:
    """An equirectangular image on a sphere at infinity around the wearer (a skybox).

    ``image`` [H, W] float32, luma in [0, 1] (the cameras are monochrome): column 0
    at longitude ``yaw`` - pi, increasing eastwards (counter-clockwise seen from
    above, world z up); row 0 at latitude +pi/2 (straight up), the last row at
    -pi/2. ``gain`` scales its brightness.
    """

    image: np.ndarray
    yaw: float = 0.0
    gain: float = 1.0


@dataclass(frozen=True, eq=False)
class Surface:
    """Per-vertex material of the body: albedo [V, 3] and a specular weight [V]."""

    albedo: np.ndarray
    specular: np.ndarray
    shininess: float = 20.0


@dataclass(frozen=True, eq=False)
class FrameScene:
    """One frame: posed body, material, lights, background, camera poses.

    Attributes:
        vertices, normals: [V, 3] posed mesh (world, m) and unit normals.
        surface: the body's material.
        lights: the lights (world frame).
        ambient: ambient light, linear RGB.
        background: the skybox.
        T_world_cameras: camera label -> 4x4 pose (OpenCV camera frame in the world).
        eye: point the specular highlights are computed for (the headset), world.
    """

    vertices: np.ndarray
    normals: np.ndarray
    surface: Surface
    lights: tuple[Light, ...]
    ambient: tuple[float, float, float]
    background: Background
    T_world_cameras: dict[str, np.ndarray] = field(default_factory=dict)
    eye: np.ndarray = field(default_factory=lambda: np.zeros(3))
