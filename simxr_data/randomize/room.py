"""Random rooms: walls at random distances, a ceiling, textured floor and walls, furniture.

:func:`sample_room` draws a :class:`RoomDraw` (plain values, recorded in the
shards), :func:`resolve_room` turns one into the renderer's
:class:`~simxr_data.scene.description.Room` for a frame.

A room is drawn around an *anchor*: the point on the floor under the pelvis in
the frame the draw was made for. In its own frame (turned by ``yaw`` about z)
the four walls stand ``distances`` m from the anchor (+x, -x, +y, -y); blocks
(tables, shelves, cabinets) stand against a wall or free on the floor. When a
draw serves several frames (``--randomize sequence``) the wearer walks away
from the anchor: walls are then pushed out to stay at least
:data:`WALL_CLEARANCE_M` from the pelvis, and blocks within
:data:`BLOCK_CLEARANCE_M` of it are left out, so the body never stands in a
wall or a table.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError
from ..randomness import choose
from ..scene.description import Block, Light, Room, Texture
from .background import image_files

WALL_CLEARANCE_M = 0.8
BLOCK_CLEARANCE_M = 0.75
TEXTURE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".webp", ".tif", ".tiff")
TEXTURE_SIZE = 256  # user textures are shrunk to at most this many pixels a side
FLOOR_KINDS, FLOOR_P = ("planks", "tiles", "carpet", "concrete"), (0.3, 0.25, 0.2, 0.25)
WALL_KINDS, WALL_P = ("paint", "concrete", "tiles", "planks", "clutter"), (0.4, 0.15, 0.1, 0.1, 0.25)
BLOCK_KINDS, BLOCK_P = ("table", "shelf", "cabinet"), (0.4, 0.3, 0.3)
#: (albedo, contrast, scale) ranges per texture kind (scale in m; see Texture)
TEXTURE_RANGES = {
    "planks": ((0.15, 0.6), (0.15, 0.4), (0.08, 0.25)),
    "tiles": ((0.2, 0.8), (0.1, 0.3), (0.15, 0.6)),
    "carpet": ((0.1, 0.6), (0.1, 0.3), (0.01, 0.03)),
    "concrete": ((0.2, 0.6), (0.1, 0.3), (0.3, 1.0)),
    "paint": ((0.25, 0.7), (0.02, 0.1), (0.5, 2.0)),
    "clutter": ((0.2, 0.6), (0.4, 0.9), (0.4, 1.5)),
    "image": ((0.25, 0.7), (0.6, 1.0), (0.5, 2.0)),
}
#: (width, depth, height) ranges (m) per block kind
BLOCK_SIZES = {
    "table": ((0.6, 1.6), (0.5, 0.9), (0.7, 0.8)),
    "shelf": ((0.8, 2.0), (0.3, 0.45), (1.2, 2.2)),
    "cabinet": ((0.4, 1.0), (0.4, 0.6), (0.4, 1.0)),
}


@dataclass(frozen=True)
class TextureDraw:
    """A drawn :class:`~simxr_data.scene.description.Texture` (``image``: a user texture's file
    name for kind ``image``, else empty)."""

    kind: str
    albedo: float
    contrast: float
    scale: float
    angle: float
    seed: int
    image: str


@dataclass(frozen=True)
class BlockDraw:
    """A drawn block: ``kind``, centre (x, y) in the room's frame from the anchor (m), turn
    about z from the room's axes (rad), size (width, depth, height; m) and texture."""

    kind: str
    x: float
    y: float
    yaw: float
    size: tuple[float, float, float]
    texture: TextureDraw


@dataclass(frozen=True)
class RoomDraw:
    """A drawn room (see module doc): turn (rad), wall distances (+x, -x, +y, -y; m), height
    (m), which walls stand, whether there is a ceiling, textures and blocks."""

    yaw: float
    distances: tuple[float, float, float, float]
    height: float
    walls: tuple[bool, bool, bool, bool]
    ceiling: bool
    floor: TextureDraw
    wall: TextureDraw
    ceiling_texture: TextureDraw
    blocks: tuple[BlockDraw, ...]


def _texture(rng: np.random.Generator, kind: str, angle: float, images: tuple[str, ...]) -> TextureDraw:
    if images and rng.uniform() < 0.5:
        kind = "image"
    (a0, a1), (c0, c1), (s0, s1) = TEXTURE_RANGES[kind]
    image = images[int(rng.integers(len(images)))] if kind == "image" else ""
    return TextureDraw(
        kind,
        float(rng.uniform(a0, a1)),
        float(rng.uniform(c0, c1)),
        float(math.exp(rng.uniform(math.log(s0), math.log(s1)))),
        float(angle),
        int(rng.integers(0, 2**31 - 1)),
        image,
    )


def sample_room(rng: np.random.Generator, textures: tuple[str, ...] = ()) -> RoomDraw:
    """A random room: walls 1-4 m from the anchor, 2.4-3.2 m high, each standing with
    probability 0.85, a ceiling with 0.75, 0-4 blocks; ``textures``: user texture file
    names, each surface taking one with probability 0.5."""
    yaw = float(rng.uniform(0.0, 2 * math.pi))
    distances = tuple(float(d) for d in rng.uniform(1.0, 4.0, size=4))
    height = float(rng.uniform(2.4, 3.2))
    walls = tuple(bool(w) for w in rng.uniform(size=4) < 0.85)
    ceiling = bool(rng.uniform() < 0.75)
    floor = _texture(rng, choose(rng, FLOOR_KINDS, FLOOR_P), float(rng.integers(0, 2)) * math.pi / 2, textures)
    wall = _texture(rng, choose(rng, WALL_KINDS, WALL_P), 0.0, textures)
    ceiling_texture = _texture(rng, "paint", 0.0, ())
    blocks = []
    for _ in range(int(rng.integers(0, 5))):
        kind = choose(rng, BLOCK_KINDS, BLOCK_P)
        (w0, w1), (d0, d1), (h0, h1) = BLOCK_SIZES[kind]
        size = (float(rng.uniform(w0, w1)), float(rng.uniform(d0, d1)), float(rng.uniform(h0, h1)))
        if rng.uniform() < 0.7:  # against a wall, its back to it
            side = int(rng.integers(0, 4))
            d = distances[side] - size[1] / 2 - 0.02
            perpendicular = distances[2:] if side < 2 else distances[:2]  # the extents along the wall
            along = float(rng.uniform(-1.0, 1.0)) * max(min(perpendicular) - size[0] / 2, 0.0)
            x, y = [(d, along), (-d, along), (along, d), (along, -d)][side]
            turn = 0.0 if side >= 2 else math.pi / 2
        else:
            x, y = (float(v) for v in rng.uniform(-1.0, 1.0, size=2) * np.array(distances[::2]))
            turn = float(rng.uniform(0.0, math.pi))
        u = rng.uniform()  # shelves hold things; tables and cabinets are wood or painted
        surface = "planks" if u < 0.4 else "clutter" if u < 0.7 and kind == "shelf" else "paint"
        texture = _texture(rng, surface, 0.0, ())
        blocks.append(BlockDraw(kind, float(x), float(y), float(turn), size, texture))
    return RoomDraw(yaw, distances, height, walls, ceiling, floor, wall, ceiling_texture, tuple(blocks))


def list_textures(folder: str | Path) -> tuple[Path, ...]:
    """Image files directly in ``folder`` (sorted); an InputError if there are none."""
    return image_files(folder, TEXTURE_SUFFIXES, "textures")


@functools.lru_cache(maxsize=64)
def load_texture(path: Path) -> np.ndarray:
    """A user texture as luma [H, W] float32 scaled to mean 1 (at most :data:`TEXTURE_SIZE`
    px a side; pixel values taken as linear)."""
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise InputError(path, "cannot read this image (unsupported or corrupt)")
    h, w = img.shape
    k = TEXTURE_SIZE / max(h, w)
    if k < 1:
        img = cv2.resize(img, (max(1, round(w * k)), max(1, round(h * k))), interpolation=cv2.INTER_AREA)
    img = img.astype(np.float32)
    mean = float(img.mean())
    if mean <= 0:
        raise InputError(path, "the texture is black everywhere")
    img /= np.float32(mean)
    img.flags.writeable = False
    return img


def _resolved_texture(draw: TextureDraw, extra_angle: float, images: dict[str, Path]) -> Texture:
    image = load_texture(images[draw.image]) if draw.kind == "image" else None
    return Texture(draw.kind, draw.albedo, draw.contrast, draw.scale, draw.angle + extra_angle, draw.seed, image)


def resolve_room(
    draw: RoomDraw, anchor: np.ndarray, pelvis: np.ndarray, textures: dict[str, Path] | None = None
) -> Room:
    """The room of ``draw`` around ``anchor`` (world x, y of the floor point it was drawn for)
    for a frame whose pelvis is at ``pelvis`` (world, m; see module doc); ``textures``: user
    texture file name -> path."""
    images = textures or {}
    c, s = math.cos(draw.yaw), math.sin(draw.yaw)
    off = np.asarray(pelvis[:2], float) - np.asarray(anchor[:2], float)
    px, py = c * off[0] + s * off[1], c * off[1] - s * off[0]  # the pelvis in the room's frame
    e = draw.distances
    extent = (
        max(e[0], px + WALL_CLEARANCE_M),
        max(e[1], -px + WALL_CLEARANCE_M),
        max(e[2], py + WALL_CLEARANCE_M),
        max(e[3], -py + WALL_CLEARANCE_M),
    )
    blocks = []
    for b in draw.blocks:
        if math.hypot(b.x - px, b.y - py) - math.hypot(b.size[0], b.size[1]) / 2 < BLOCK_CLEARANCE_M:
            continue
        centre = (float(anchor[0] + c * b.x - s * b.y), float(anchor[1] + s * b.x + c * b.y))
        blocks.append(Block(centre, draw.yaw + b.yaw, b.size, _resolved_texture(b.texture, 0.0, images)))
    return Room(
        centre=(float(anchor[0]), float(anchor[1])),
        yaw=draw.yaw,
        extent=extent,
        height=draw.height,
        walls=draw.walls,
        ceiling=draw.ceiling,
        floor=_resolved_texture(draw.floor, draw.yaw, images),
        wall=_resolved_texture(draw.wall, 0.0, images),
        ceiling_texture=_resolved_texture(draw.ceiling_texture, 0.0, images),
        blocks=tuple(blocks),
    )


def lights_inside(
    lights: tuple[Light, ...], room: Room, body: np.ndarray, wall_margin: float = 0.5, ceiling_margin: float = 0.3
) -> tuple[Light, ...]:
    """Point and spot lights brought inside ``room``: each one outside it (or nearer than
    ``wall_margin`` m to a wall, ``ceiling_margin`` m to the ceiling) slides along the
    line from ``body`` (world, m: the point its irradiance was drawn for) until it is
    inside, and its intensity is scaled by the squared ratio of the distances, so that the
    body gets the same light from the same direction. Directional lights are as they are."""
    c, s = math.cos(room.yaw), math.sin(room.yaw)
    e = room.extent
    lo = np.array([-e[1] + wall_margin, -e[3] + wall_margin, 0.05])
    hi = np.array([e[0] - wall_margin, e[2] - wall_margin, room.height - ceiling_margin])
    R = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> room frame
    centre = np.array([room.centre[0], room.centre[1], 0.0])
    b = R @ (np.asarray(body, float) - centre)
    out = []
    for light in lights:
        p = R @ (np.asarray(light.position, float) - centre)
        if light.kind == "directional" or ((p >= lo) & (p <= hi)).all():
            out.append(light)
            continue
        # the largest fraction k of the way from the body to the light that stays inside the box
        k = 1.0
        for axis in range(3):
            step = p[axis] - b[axis]
            if step > 0 and p[axis] > hi[axis]:
                k = min(k, max(hi[axis] - b[axis], 0.0) / step)
            elif step < 0 and p[axis] < lo[axis]:
                k = min(k, max(b[axis] - lo[axis], 0.0) / -step)
        k = max(k, 1e-3)
        position = R.T @ (b + k * (p - b)) + centre
        out.append(
            Light(light.kind, light.colour, light.intensity * k * k, light.direction, tuple(position), light.cone)
        )
    return tuple(out)
