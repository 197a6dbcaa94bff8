"""The room around the body, ray cast at the stored image size: floor, walls, ceiling, blocks.

Every output pixel's ray (world frame, from its camera's centre) is met with
the room's surfaces (:class:`~.scene.Room`): the floor plane z = 0, the walls
and ceiling of a turned box, and the blocks (turned boxes on the floor, by the
slab method); the nearest hit is shaded, the rays that meet nothing see the
background. The body is drawn over the result: it stands inside the room,
nearer to the headset than any wall or block, so the room never hides it.

Shading is in luma, as the body's (:mod:`.shading`): ``albedo * (ambient +
sum_l E_l max(n.l, 0))``, clipped to [0, 1], with point and spot lights
attenuated by 1/d^2 and spots by their cone. The main light (the one giving
the most light at the pelvis) casts the body's shadow on the floor
(:func:`floor_shadow`): the body's vertices projected along the light onto
the floor, splatted into 2.5 cm cells, closed and softened; where the shadow
lies the floor gets no light from it. Walls and blocks cast no shadows, and
lights are not blocked by walls (the sampler keeps point and spot lights
inside the room).

Costs are per hit point: :class:`RoomCameras` casts one ray per 2x2 block of
output pixels, all cameras of a frame in one call, and upsamples the shaded
room (premultiplied by where the rays met it) bilinearly to the stored size,
which also smooths the edges of walls and blocks; the body is drawn over it
at the full size.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..cameras.fov import valid_pixels_and_rays
from ..randomize.colour import LUMA_WEIGHTS
from .lookup import lookup
from .scene import FrameScene, Light, Room, Texture
from .textures import texture_albedo

f32 = np.float32
SHADOW_CELL_M = 0.025
SHADOW_MAX_CELLS = 480  # a side; larger footprints get coarser cells
FLOOR, CEILING, WALL_X, WALL_Y = 0, 1, 2, 3  # surface ids; block k is 4 + k


@dataclass(frozen=True, eq=False)
class FloorShadow:
    """The body's shadow on the floor from ``scene.lights[light]``: ``coverage`` [H, W]
    float32 in [0, 1] over square floor cells ``cell`` m wide, the centre of cell (row 0,
    column 0) at world (x, y) = ``origin``; rows along y, columns along x."""

    coverage: np.ndarray
    origin: tuple[float, float]
    cell: float
    light: int


def light_luma(light: Light) -> float:
    """The light's luma energy (colour luma times intensity)."""
    return float(np.dot(LUMA_WEIGHTS, light.colour)) * float(light.intensity)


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
    v = vertices[::2]  # every other vertex: about 1.5 cm apart on the body, under a 2.5 cm cell
    v = v[v[:, 2] > 0.0]
    if light.kind == "directional":
        d = np.asarray(light.direction, float)
        if d[2] > -0.15:
            return None
        flat = v[:, :2] - (v[:, 2:3] / d[2]) * d[:2]
        stretch = 1.0 / -d[2]
    else:
        p = np.asarray(light.position, float)
        if p[2] < v[:, 2].max() + 0.05:
            return None
        flat = p[:2] + (v[:, :2] - p[:2]) * (p[2] / (p[2] - v[:, 2]))[:, None]
        stretch = float(p[2] / (p[2] - v[:, 2].max()))
    flat = flat[np.linalg.norm(flat - at[:2], axis=1) < 8.0]
    if not len(flat):
        return None
    lo, hi = flat.min(0), flat.max(0)
    cell = max(SHADOW_CELL_M, float((hi - lo).max()) / (SHADOW_MAX_CELLS - 16))
    origin = lo - 8 * cell
    size = np.ceil((hi - origin) / cell).astype(int) + 9
    grid = np.zeros((size[1], size[0]), np.uint8)
    ij = np.rint((flat - origin) / cell).astype(int)
    grid[ij[:, 1], ij[:, 0]] = 255
    r = int(np.clip(np.ceil(0.6 * stretch * SHADOW_CELL_M / cell), 1, 4))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    grid = cv2.morphologyEx(grid, cv2.MORPH_CLOSE, kernel)
    coverage = cv2.GaussianBlur(grid.astype(f32) * f32(1 / 255), (0, 0), 1.0)
    return FloorShadow(coverage, (float(origin[0]), float(origin[1])), cell, k)


def _turn(yaw: float, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) turned by ``-yaw`` about z: world axes into a frame turned by ``yaw``."""
    c, s = f32(np.cos(yaw)), f32(np.sin(yaw))
    return c * x + s * y, c * y - s * x


def _unturn(yaw: float, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return _turn(-yaw, x, y)


@dataclass(frozen=True, eq=False)
class RoomHits:
    """Where rays meet the room: ``t`` [N] (m along the ray; inf: nothing), ``surface``
    [N] (surface id, see the module's constants), ``axis`` [N] (for blocks: the face's
    axis in the block's frame, 0 x, 1 y, 2 top) and the hit points [3, N] (world)."""

    t: np.ndarray
    surface: np.ndarray
    axis: np.ndarray
    points: np.ndarray


def intersect(room: Room, origins: np.ndarray, rays: np.ndarray) -> RoomHits:
    """The first room surface along each ray: origins [3, N] or [3, 1] and unit directions
    [3, N] (world, m)."""
    inf = f32(np.inf)
    ox, oy, oz = (np.broadcast_to(o, rays.shape[1:]) for o in origins)
    dx, dy, dz = rays
    H = f32(room.height)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t_floor = np.where(dz < -1e-6, -oz / dz, inf)
        # walls and ceiling in the room's frame
        cx, cy = room.centre
        rx, ry = _turn(room.yaw, ox - f32(cx), oy - f32(cy))
        rdx, rdy = _turn(room.yaw, dx, dy)
        e = [f32(v) for v in room.extent]
        t_ceiling = np.where(dz > 1e-6, (H - oz) / dz, inf)
        if room.ceiling:
            inside = (np.abs(rx + t_ceiling * rdx - (e[0] - e[1]) / 2) <= (e[0] + e[1]) / 2) & (
                np.abs(ry + t_ceiling * rdy - (e[2] - e[3]) / 2) <= (e[2] + e[3]) / 2
            )
            t_ceiling = np.where(inside, t_ceiling, inf)
        else:
            t_ceiling = np.full_like(t_floor, inf)
        walls = []
        for r, rd, (pos, neg), (has_pos, has_neg) in (
            (rx, rdx, (e[0], e[1]), room.walls[:2]),
            (ry, rdy, (e[2], e[3]), room.walls[2:]),
        ):
            t = np.where(rd > 0, (pos - r) / rd, (-neg - r) / rd)
            present = np.where(rd > 0, has_pos, has_neg) & (rd != 0)
            z = oz + t * dz
            walls.append(np.where(present & (t > 0) & (z >= 0) & (z <= H), t, inf))
        candidates = [t_floor, t_ceiling, *walls]
        axes = []
        for block in room.blocks:
            t, axis = _box_entry(block, ox, oy, oz, dx, dy, dz)
            candidates.append(t)
            axes.append(axis)
    stack = np.stack(candidates)
    surface = np.argmin(stack, axis=0)
    t = np.take_along_axis(stack, surface[None], 0)[0]
    axis = np.zeros_like(surface)
    for k, a in enumerate(axes):
        sel = surface == 4 + k
        axis[sel] = a[sel]
    safe = np.where(np.isfinite(t), t, 0.0).astype(f32)
    points = np.stack([ox + safe * dx, oy + safe * dy, oz + safe * dz])
    return RoomHits(t, surface, axis, points)


def _box_entry(block, ox, oy, oz, dx, dy, dz) -> tuple[np.ndarray, np.ndarray]:
    """Where rays enter ``block`` (inf where they miss it or start inside) and the axis of
    the face they enter by (0, 1: sides along the block's x, y; 2: the top)."""
    bx, by = block.centre
    lx, ly = _turn(block.yaw, ox - f32(bx), oy - f32(by))
    ldx, ldy = _turn(block.yaw, dx, dy)
    hx, hy, hz = (f32(s / 2) for s in block.size)
    near, far = [], []
    for o, d, lo, hi in ((lx, ldx, -hx, hx), (ly, ldy, -hy, hy), (oz, dz, f32(0.0), 2 * hz)):
        inv = f32(1.0) / d
        t1, t2 = (lo - o) * inv, (hi - o) * inv
        near.append(np.fmin(t1, t2))
        far.append(np.fmax(t1, t2))
    near = np.stack(near)
    t_in, t_out = near.max(0), np.min(far, axis=0)
    hit = (t_in <= t_out) & (t_in > 1e-4)
    return np.where(hit, t_in, f32(np.inf)), near.argmax(0)


def surface_frame(room: Room, hits: RoomHits, rays: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit normals [3, N] (world, facing the ray) and texture coordinates u, v [N] (m) of
    the hit points."""
    p, s = hits.points, hits.surface
    normal = np.zeros_like(p)
    u, v = p[0].copy(), p[1].copy()  # floor and ceiling: world x, y
    normal[2] = np.where(s == CEILING, -1.0, 1.0)
    cx, cy = room.centre
    rx, ry = _turn(room.yaw, p[0] - f32(cx), p[1] - f32(cy))
    rdx, rdy = _turn(room.yaw, rays[0], rays[1])
    for sid, along, dirn, local in ((WALL_X, ry, rdx, (1.0, 0.0)), (WALL_Y, rx, rdy, (0.0, 1.0))):
        sel = s == sid
        sign = -np.sign(dirn[sel])
        nx, ny = _unturn(room.yaw, sign * f32(local[0]), sign * f32(local[1]))
        normal[0, sel], normal[1, sel], normal[2, sel] = nx, ny, 0.0
        u[sel], v[sel] = along[sel], p[2, sel]
    for k, block in enumerate(room.blocks):
        sel = s == 4 + k
        if not sel.any():
            continue
        bx, by = block.centre
        lx, ly = _turn(block.yaw, p[0, sel] - f32(bx), p[1, sel] - f32(by))
        ldx, ldy = _turn(block.yaw, rays[0, sel], rays[1, sel])
        a = hits.axis[sel]
        local = np.zeros((3, int(sel.sum())), f32)
        local[0] = np.where(a == 0, -np.sign(ldx), 0.0)
        local[1] = np.where(a == 1, -np.sign(ldy), 0.0)
        local[2] = np.where(a == 2, 1.0, 0.0)
        nx, ny = _unturn(block.yaw, local[0], local[1])
        normal[0, sel], normal[1, sel], normal[2, sel] = nx, ny, local[2]
        u[sel] = np.where(a == 0, ly, lx)
        v[sel] = np.where(a == 2, ly, p[2, sel])
    return normal, u, v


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
    hits = intersect(room, origins, rays)
    hit = np.isfinite(hits.t)
    luma = np.zeros(hits.t.shape, f32)
    if not hit.any():
        return luma, hit
    sub = RoomHits(hits.t[hit], hits.surface[hit], hits.axis[hit], hits.points[:, hit])
    d = rays[:, hit]
    normal, u, v = surface_frame(room, sub, d)
    facing = np.maximum(np.abs(_dot(normal, d)), f32(0.05))
    footprint = sub.t * np.broadcast_to(np.asarray(pixel_angle, f32), hit.shape)[hit] / facing
    albedo = np.empty(sub.t.shape, f32)
    for tex, ids in _textures(room):
        sel = np.isin(sub.surface, ids)
        if sel.any():
            albedo[sel] = texture_albedo(tex, u[sel], v[sel], footprint[sel])
    light = np.full(sub.t.shape, f32(ambient))
    on_floor = sub.surface == FLOOR
    p = sub.points
    for k, lt in enumerate(lights):
        energy = f32(light_luma(lt))
        if lt.kind == "directional":
            to_light = -np.asarray(lt.direction, f32)[:, None]
            e = np.full(sub.t.shape, energy)
        else:
            off = np.asarray(lt.position, f32)[:, None] - p
            dist2 = np.maximum(_dot(off, off), f32(1e-4))
            to_light = off / np.sqrt(dist2)
            e = energy / dist2
            if lt.kind == "spot":
                cos = -np.einsum("in,i->n", to_light, np.asarray(lt.direction, f32))
                e = e * _smoothstep(np.cos(lt.cone[1]), np.cos(lt.cone[0]), cos).astype(f32)
        lambert = np.maximum(_dot(normal, to_light), f32(0.0))
        if shadow is not None and shadow.light == k and room.shadows:
            lambert = np.where(on_floor, lambert * (f32(1.0) - _shadow_at(shadow, p[0], p[1])), lambert)
        light += e * lambert
    luma[hit] = np.clip(albedo * light, 0.0, 1.0)
    return luma, hit


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-column dot products of [3, N] arrays (b may be [3, 1])."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _shadow_at(shadow: FloorShadow, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The shadow's coverage at world floor points (x, y) [N] (bilinear; 0 outside its grid)."""
    mx = (x - f32(shadow.origin[0])) * f32(1 / shadow.cell)
    my = (y - f32(shadow.origin[1])) * f32(1 / shadow.cell)
    return lookup(shadow.coverage, mx, my)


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

    def __init__(self, rig_out, scale: int = 2):
        self.labels = rig_out.labels
        self._sizes, self._rays, self._valid, self._angles = [], [], [], []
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
            self._valid.append(valid)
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
        kernel = np.ones((3, 3), np.uint8)
        for valid, size in zip(self._valid, self._sizes):
            n = int(valid.sum())
            lum, cover = np.zeros(valid.shape, f32), np.zeros(valid.shape, f32)
            lum[valid], cover[valid] = luma[start : start + n], hit[start : start + n]
            start += n
            # blocks just outside the valid region take a neighbour's value, so that upsampling
            # does not darken the region's rim
            lum = np.where(valid, lum, cv2.dilate(lum, kernel))
            cover = np.where(valid, cover, cv2.dilate(cover, kernel))
            out.append((self._to_size(lum, size), self._to_size(cover, size)))
        return out

    @staticmethod
    def _to_size(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        return image if image.shape[::-1] == size else cv2.resize(image, size, interpolation=cv2.INTER_LINEAR)

    def upsample(self, i: int, blocks: np.ndarray) -> np.ndarray:
        """A per-block image [h / scale, w / scale] of camera ``i`` at the stored size (bilinear)."""
        return self._to_size(blocks, self._sizes[i])
