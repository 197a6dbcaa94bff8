"""What one frame shows, as plain data: the body, its lights, the room, the background, the cameras.

Nothing here knows about pyrender; :mod:`.backend` draws it. World frame
(Z up, metres); colours linear RGB in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

LIGHT_KINDS = ("directional", "point", "spot")
TEXTURE_KINDS = ("planks", "tiles", "carpet", "concrete", "paint", "clutter", "image")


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
    """The environment at infinity around the wearer, as a cube map of luma.

    ``faces`` [6, n + 2, n + 2] float32 in [0, 1] (the cameras are monochrome): faces
    +x, -x, +y, -y, +z, -z of the world frame, each with a one-pixel border continuing
    its neighbours (the convention of :mod:`simxr_data.randomize.background`); turned
    by ``yaw`` (rad, counter-clockwise seen from above, world z up) and its brightness
    scaled by ``gain``.
    """

    faces: np.ndarray
    yaw: float = 0.0
    gain: float = 1.0


@dataclass(frozen=True, eq=False)
class Surface:
    """Per-vertex material of the body: albedo [V, 3] and a specular weight [V]."""

    albedo: np.ndarray
    specular: np.ndarray
    shininess: float = 20.0


@dataclass(frozen=True, eq=False)
class Texture:
    """A surface pattern in luma over a plane's coordinates (u, v) in metres.

    Attributes:
        kind: one of :data:`TEXTURE_KINDS`: procedural wood ``planks`` (boards
            ``scale`` wide), ``tiles`` (``scale`` square, with grout), ``carpet`` (fine
            noise of ``scale`` cells), ``concrete`` (blotches of ``scale``), ``paint``
            (nearly flat), ``clutter`` (things on a wall or shelf: rectangles from
            ``scale`` down to 1/16 of it), or a user ``image`` repeated every ``scale`` metres.
        albedo: mean luma albedo in [0, 1].
        contrast: the pattern's relative amplitude around the albedo.
        scale: the pattern's size (m; see ``kind``).
        angle: the pattern's turn in its plane (rad).
        seed: the pattern's own random values.
        image: [H, W] float32 luma of a user texture, mean 1 (kind ``image``), else None.
    """

    kind: str
    albedo: float
    contrast: float
    scale: float
    angle: float = 0.0
    seed: int = 0
    image: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.kind not in TEXTURE_KINDS:
            raise ValueError(f"unknown texture kind {self.kind!r}; known: {TEXTURE_KINDS}")


@dataclass(frozen=True, eq=False)
class Block:
    """A box standing on the floor (a table, a shelf, a cabinet): its centre on the floor
    (world x, y, m), turn about z (rad), full size along its own x, y and up (m), texture."""

    centre: tuple[float, float]
    yaw: float
    size: tuple[float, float, float]
    texture: Texture


@dataclass(frozen=True, eq=False)
class Room:
    """A room around the wearer: the floor (the plane z = 0, on which the motion stands),
    up to four walls and a ceiling, and blocks on the floor (world frame, m).

    The walls are the sides of a box turned by ``yaw`` about z around ``centre`` (world
    x, y): in its own frame they stand at x = +``extent[0]``, x = -``extent[1]``,
    y = +``extent[2]`` and y = -``extent[3]``, each drawn if its ``walls`` flag is set
    (an open side shows the background); ``height`` is the walls' (and the ceiling's)
    height. ``shadows``: whether the main light casts the body's shadow on the floor.
    """

    centre: tuple[float, float]
    yaw: float
    extent: tuple[float, float, float, float]
    height: float
    walls: tuple[bool, bool, bool, bool]
    ceiling: bool
    floor: Texture
    wall: Texture
    ceiling_texture: Texture
    blocks: tuple[Block, ...] = ()
    shadows: bool = True

    @property
    def closed(self) -> bool:
        """Whether every wall and the ceiling stand (then no ray from inside leaves the room)."""
        return all(self.walls) and self.ceiling


@dataclass(frozen=True, eq=False)
class SceneInFrame:
    """A user's scene mesh around the body in one frame: which (``name``, its file's name; the
    mesh itself is handed to the renderer once per sequence), where (``T_world_scene``, 4x4,
    scene frame -> world) and its albedo ``tint`` (linear RGB factors)."""

    name: str
    T_world_scene: np.ndarray
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0)


@dataclass(frozen=True, eq=False)
class FrameScene:
    """One frame: posed body, material, lights, background, camera poses.

    Attributes:
        vertices, normals: [V, 3] posed mesh (world, m) and unit normals.
        surface: the body's material.
        lights: the lights (world frame).
        ambient: ambient light, linear RGB.
        background: the environment at infinity (seen where no room surface is).
        T_world_cameras: camera label -> 4x4 pose (OpenCV camera frame in the world).
        eye: point the specular highlights are computed for (the headset), world.
        room: the room around the body (None: the background alone, a sphere at infinity).
        mesh: a scene mesh around the body instead of a room (None: none).
    """

    vertices: np.ndarray
    normals: np.ndarray
    surface: Surface
    lights: tuple[Light, ...]
    ambient: tuple[float, float, float]
    background: Background
    T_world_cameras: dict[str, np.ndarray] = field(default_factory=dict)
    eye: np.ndarray = field(default_factory=lambda: np.zeros(3))
    room: Room | None = None
    mesh: SceneInFrame | None = None
