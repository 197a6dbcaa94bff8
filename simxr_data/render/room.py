"""The room around the body, ray cast at the stored image size: floor, walls, ceiling, blocks.

Every output pixel's ray (world frame, from its camera's centre) is met with
the room's surfaces (:class:`~simxr_data.scene.description.Room`): the floor plane z = 0, the walls
and ceiling of a turned box, and the blocks (turned boxes on the floor, by the
slab method); the nearest hit is shaded, the rays that meet nothing see the
background. The body is drawn over the result: it stands inside the room,
nearer to the headset than any wall or block, so the room never hides it.
The per-ray work (hits, surface frames, irradiance) is one compiled loop,
:func:`.room_rays.cast`; the textures are evaluated here, point by point
(:mod:`.textures`).

Shading is in luma, as the body's (:mod:`.shading`): albedo times the irradiance
of :mod:`.room_rays`, clipped to [0, 1]. The main light (the one giving the
most light at the pelvis) casts the body's shadow on the floor
(:func:`floor_shadow`): the body's vertices projected along the light onto
the floor, splatted into 2.5 cm cells, closed and softened; where the shadow
lies the floor gets no light from it. Walls and blocks cast no shadows, and
lights are not blocked by walls (the sampler keeps point and spot lights
inside the room).

Costs are per hit point: :class:`RoomCameras` casts one ray per output pixel
(or, with ``scale`` 2, per 2x2 block of them, upsampled bilinearly to the stored
size: a quarter of the rays, but half the room's detail, which real frames do
show; docs/realism.md), all cameras of a frame in one call; the body is drawn
over the room at the full size.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..cameras.fov import valid_pixels_and_rays
from ..randomize.colour import LUMA_WEIGHTS
from ..scene.description import FrameScene, Light, Room, Texture
from .room_rays import (
    CEILING,
    FLOOR,
    WALL_X,
    WALL_Y,
    cast,
    light_luma,
    pack_lights,
    pack_room,
    project_to_floor,
    splat,
    warm_up,
)
from .textures import texture_albedo

f32 = np.float32
SHADOW_CELL_M = 0.025
SHADOW_MAX_CELLS = 480  # a side; larger footprints get coarser cells


@dataclass(frozen=True, eq=False)
class FloorShadow:
    """The body's shadow on the floor from ``scene.lights[light]``: ``coverage`` [H, W]
    float32 in [0, 1] over square floor cells ``cell`` m wide, the centre of cell (row 0,
    column 0) at world (x, y) = ``origin``; rows along y, columns along x."""

    coverage: np.ndarray
    origin: tuple[float, float]
    cell: float
    light: int


def main_light(lights: tuple[Light, ...], at: np.ndarray) -> int | None:
    """Index of the light giving the most irradiance at ``at`` (world, m; cone and 1/d^2
    counted, facing not), None without lights."""
    best, index = 0.0, None
    for k, light in enumerate(lights):
        e = light_luma(light)
        if light.kind != "directional":
            d = at - np.asarray(light.position)
            dist2 = max(float(d @ d), 1e-4)
            e /= dist2
            if light.kind == "spot":
                cos = float(np.dot(d / np.sqrt(dist2), light.direction))
                e *= _smoothstep(np.cos(light.cone[1]), np.cos(light.cone[0]), cos)
        if e > best:
            best, index = e, k
    return index


def _smoothstep(lo: float, hi: float, x):
    t = np.clip((x - lo) / max(hi - lo, 1e-6), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def floor_shadow(vertices: np.ndarray, lights: tuple[Light, ...], at: np.ndarray) -> FloorShadow | None:
    """The shadow the body (posed vertices [V, 3], world) casts on the floor from the main
    light at ``at`` (see :func:`main_light`); None if there is no light, or it comes from
    below the body or nearly along the floor."""
    k = main_light(lights, at)
    if k is None:
        return None
    light = lights[k]
    # every other vertex: about 1.5 cm apart on the body, under a 2.5 cm cell
    if light.kind == "directional":
        d = np.asarray(light.direction, float)
        if d[2] > -0.15:
            return None
        stretch = 1.0 / -d[2]
    else:
        d = np.asarray(light.position, float)
        top = float(vertices[::2, 2].max())
        if d[2] < top + 0.05:
            return None
        stretch = float(d[2] / (d[2] - top))
    flat = project_to_floor(vertices, light.kind == "directional", d, float(at[0]), float(at[1]), 8.0)
    if not len(flat):
        return None
    lo, hi = flat.min(0), flat.max(0)
    cell = max(SHADOW_CELL_M, float((hi - lo).max()) / (SHADOW_MAX_CELLS - 16))
    origin = lo - 8 * cell
    size = np.ceil((hi - origin) / cell).astype(int) + 9
    grid = np.zeros((size[1], size[0]), np.uint8)
    splat(grid, flat, float(origin[0]), float(origin[1]), cell)
    r = int(np.clip(np.ceil(0.6 * stretch * SHADOW_CELL_M / cell), 1, 4))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    grid = cv2.morphologyEx(grid, cv2.MORPH_CLOSE, kernel)
    coverage = cv2.GaussianBlur(grid.astype(f32) * f32(1 / 255), (0, 0), 1.0)
    return FloorShadow(coverage, (float(origin[0]), float(origin[1])), cell, k)


@dataclass(frozen=True, eq=False)
class RoomHits:
    """Where rays meet the room: ``t`` [N] (m along the ray; inf: nothing) and ``surface``
    [N] (surface id, see the module's constants; -1: nothing)."""

    t: np.ndarray
    surface: np.ndarray


def _cast(room: Room, lights: tuple[Light, ...], ambient: float, shadow: FloorShadow | None, origins, rays, angles):
    """:func:`.room_rays.cast` of the room and lights (origins [3, N] or [3, 1])."""
    shell, blocks = pack_room(room)
    rays = np.ascontiguousarray(rays, f32)
    origins = np.ascontiguousarray(np.broadcast_to(np.asarray(origins, f32), rays.shape))
    angles = np.ascontiguousarray(np.broadcast_to(np.asarray(angles, f32), rays.shape[1:]))
    if shadow is not None and room.shadows:
        grid, frame, light = shadow.coverage, np.array([*shadow.origin, shadow.cell], f32), shadow.light
    else:
        grid, frame, light = np.zeros((1, 1), f32), np.ones(3, f32), -1
    return cast(origins, rays, angles, shell, blocks, pack_lights(lights), f32(ambient), grid, frame, light)


def intersect(room: Room, origins: np.ndarray, rays: np.ndarray) -> RoomHits:
    """The first room surface along each ray: origins [3, N] or [3, 1] and unit directions
    [3, N] (world, m)."""
    t, surface, *_ = _cast(room, (), 0.0, None, origins, rays, 0.0)
    return RoomHits(t, surface)


def _textures(room: Room) -> list[tuple[Texture, list[int]]]:
    """Each texture of the room with the surface ids it covers."""
    out = [(room.floor, [FLOOR]), (room.ceiling_texture, [CEILING]), (room.wall, [WALL_X, WALL_Y])]
    return out + [(b.texture, [4 + k]) for k, b in enumerate(room.blocks)]


def shade_room(
    room: Room,
    lights: tuple[Light, ...],
    ambient: float,
    shadow: FloorShadow | None,
    origins: np.ndarray,
    rays: np.ndarray,
    pixel_angle: np.ndarray | float,
) -> tuple[np.ndarray, np.ndarray]:
    """Luma [N] float32 of the room seen along rays [3, N] from origins [3, N] or [3, 1]
    (world, m), each ray a pixel ``pixel_angle`` rad wide, and whether it met the room [N]
    (luma 0 where not). ``ambient``: the ambient light's luma."""
    _, surface, u, v, footprint, light = _cast(room, lights, ambient, shadow, origins, rays, pixel_angle)
    luma = np.zeros(surface.shape, f32)
    for tex, ids in _textures(room):
        sel = np.flatnonzero(surface == ids[0]) if len(ids) == 1 else np.flatnonzero(np.isin(surface, ids))
        if len(sel):
            luma[sel] = texture_albedo(tex, u[sel], v[sel], footprint[sel]) * light[sel]
    np.clip(luma, 0.0, 1.0, out=luma)
    return luma, surface >= 0


def _rim(valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The invalid blocks next to valid ones (flat indices [R]) and the flat indices [R, 9] of
    their 3x3 neighbourhoods, ``valid.size`` where a neighbour falls outside the image."""
    h, w = valid.shape
    near = cv2.dilate(valid.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool) & ~valid
    rows, cols = np.nonzero(near)
    dr, dc = np.divmod(np.arange(9), 3)
    r, c = rows[:, None] + dr - 1, cols[:, None] + dc - 1
    inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
    return rows * w + cols, np.where(inside, r * w + c, valid.size)


def pixel_angles(rays: np.ndarray) -> np.ndarray:
    """The angle (rad) between each pixel's ray and its right-hand (else left-hand) neighbour's,
    [h, w] float32 from rays [h, w, 3]: the pixel's angular size, for texture filtering."""
    cos = np.clip(np.einsum("hwi,hwi->hw", rays[:, 1:], rays[:, :-1]), -1.0, 1.0)
    step = np.arccos(cos).astype(f32)
    return np.concatenate([step, step[:, -1:]], axis=1)


class RoomCameras:
    """The room as every camera of a rig sees it, at the rig's stored size (``rig_out``).

    Rays go through the centres of blocks of ``scale`` x ``scale`` output pixels (1 where
    a side does not divide), camera frame, cached; :meth:`render` casts them for a frame.
    """

    def __init__(self, rig_out, scale: int = 1):
        warm_up()
        self.labels = rig_out.labels
        self._sizes, self._rays, self._angles, self._shapes = [], [], [], []
        self._filled: list[np.ndarray] = []  # flat indices of the valid blocks
        self._rims: list[tuple[np.ndarray, np.ndarray]] = []  # rim blocks, their 3x3 neighbourhoods
        #: per camera, the rays [3, h / scale, w / scale] of every block (camera frame; the optical
        #: axis where invalid), for what else is looked up per block (the background)
        self.block_rays: list[np.ndarray] = []
        for c in rig_out.cameras:
            w, h = c.camera.size
            k = scale if w % scale == 0 and h % scale == 0 else 1
            u, v = np.meshgrid(np.arange(w // k) * k + (k - 1) / 2, np.arange(h // k) * k + (k - 1) / 2)
            rays, valid = valid_pixels_and_rays(c.camera, np.stack([u, v], -1))
            rays = np.where(valid[..., None], rays, [0.0, 0.0, 1.0])
            self._sizes.append((w, h))
            self._shapes.append(valid.shape)
            self._filled.append(np.flatnonzero(valid))
            self._rims.append(_rim(valid))
            self._rays.append(np.ascontiguousarray(rays[valid].T.astype(f32)))  # [3, n]
            self._angles.append(pixel_angles(rays)[valid])
            self.block_rays.append(np.ascontiguousarray(rays.transpose(2, 0, 1).astype(f32)))

    def render(self, scene: FrameScene) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per camera (the rig's order): the room's luma premultiplied by its coverage and
        the coverage (where rays met the room), [h, w] float32 at the stored size."""
        origins, rays = [], []
        for label, r in zip(self.labels, self._rays):
            T = scene.T_world_cameras[label]
            rays.append(T[:3, :3].astype(f32) @ r)
            origins.append(np.broadcast_to(T[:3, 3].astype(f32)[:, None], r.shape))
        shadow = floor_shadow(scene.vertices, scene.lights, scene.vertices.mean(0))
        ambient = float(np.dot(LUMA_WEIGHTS, scene.ambient))
        luma, hit = shade_room(
            scene.room,
            scene.lights,
            ambient,
            shadow,
            np.concatenate(origins, 1),
            np.concatenate(rays, 1),
            np.concatenate(self._angles),
        )
        out, start = [], 0
        for filled, (rim, around), shape, size in zip(self._filled, self._rims, self._shapes, self._sizes):
            n = len(filled)
            blocks = np.zeros((shape[0] * shape[1] + 1, 2), f32)  # luma, coverage; the last row stays 0
            blocks[filled, 0], blocks[filled, 1] = luma[start : start + n], hit[start : start + n]
            start += n
            # blocks just outside the valid region take their neighbours' largest values, so
            # that upsampling does not darken the region's rim (a 3x3 dilation of the rim alone)
            blocks[rim] = blocks[around].max(axis=1)
            both = self._to_size(blocks[:-1].reshape(*shape, 2), size)
            out.append((both[..., 0], both[..., 1]))
        return out

    @staticmethod
    def _to_size(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        return image if image.shape[::-1] == size else cv2.resize(image, size, interpolation=cv2.INTER_LINEAR)

    def upsample(self, i: int, blocks: np.ndarray) -> np.ndarray:
        """A per-block image [h / scale, w / scale] of camera ``i`` at the stored size (bilinear)."""
        return self._to_size(blocks, self._sizes[i])
