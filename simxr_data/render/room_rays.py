"""The room's rays, compiled: where each meets the room and the light it finds there.

:func:`cast` is the per-ray work of :mod:`.room` (first hit, surface frame,
irradiance), compiled with numba: a ray meets a dozen planes and boxes, and as
array code the same work made some sixty passes over every ray's numbers
(about 6 ms a frame for four cameras; compiled, a few tenths of that). The room
and the lights arrive as plain arrays (:func:`pack_room`, :func:`pack_lights`).
:func:`project_to_floor` and :func:`splat` are the per-vertex work of the
body's shadow (:func:`.room.floor_shadow`): its vertices sent along the light
onto the floor, and the floor cells they land in.

Geometry, all float32, world frame (z up, m): the floor is z = 0; the walls
are the sides of a box turned by the room's yaw about z around its centre, at
x = +e0, x = -e1, y = +e2, y = -e3 in that box's frame, from the floor to the
room's height; the ceiling is z = height inside the walls; blocks are boxes
turned by their own yaw, standing on the floor, entered by the slab method.
A ray's first hit with t > 0 counts (t: m along the unit ray); on ties the
first surface in the order floor, ceiling, x walls, y walls, blocks.
Normals face the ray. Texture coordinates (m): floor and ceiling world (x,
y); x walls (the room's y, z); y walls (the room's x, z); block sides (the
other horizontal block axis, z), block tops (block x, y).

Irradiance (luma): ``ambient + sum_l E_l max(n.l, 0)`` with point and spot
lights attenuated by ``1 / max(d^2, 1e-4)`` and spots by
``smoothstep(cos outer, cos inner, cos angle)``; on the floor the shadow
light's term is scaled by ``1 - coverage`` of the body's shadow (bilinear in
its grid, 0 outside).
"""

from __future__ import annotations

import numba
import numpy as np

from ..randomize.colour import LUMA_WEIGHTS
from ..randomize.noise import lattice_hash, value_noise_2d, value_noise_3d
from ..scene.description import LIGHT_KINDS, Light, Room

f32 = np.float32
FLOOR, CEILING, WALL_X, WALL_Y = 0, 1, 2, 3  # surface ids; block k is 4 + k
NO_HIT = -1


def pack_room(room: Room) -> tuple[np.ndarray, np.ndarray]:
    """The room as arrays: ``shell`` [11] float32 (centre x, y, cos yaw, sin yaw, extents e0-e3,
    height, ceiling 0/1, wall flags as bits 1, 2, 4, 8) and ``blocks`` [B, 7] float32 (centre
    x, y, cos yaw, sin yaw, half sizes x, y and full height)."""
    walls = sum(1 << k for k, w in enumerate(room.walls) if w)
    shell = np.array(
        [*room.centre, np.cos(room.yaw), np.sin(room.yaw), *room.extent, room.height, float(room.ceiling), walls], f32
    )
    blocks = np.array(
        [[*b.centre, np.cos(b.yaw), np.sin(b.yaw), b.size[0] / 2, b.size[1] / 2, b.size[2]] for b in room.blocks],
        f32,
    ).reshape(-1, 7)
    return shell, blocks


def light_luma(light: Light) -> float:
    """The light's luma energy (colour luma times intensity)."""
    return float(np.dot(LUMA_WEIGHTS, light.colour)) * float(light.intensity)


def pack_lights(lights: tuple[Light, ...]) -> np.ndarray:
    """The lights as [L, 12] float32 rows: kind (index in ``LIGHT_KINDS``), luma energy
    (:func:`light_luma`), direction (3), position (3), cos outer, cos inner, 0, 0."""
    rows = np.zeros((len(lights), 12), f32)
    for k, lt in enumerate(lights):
        rows[k, :8] = [LIGHT_KINDS.index(lt.kind), light_luma(lt), *lt.direction, *lt.position]
        rows[k, 8:10] = np.cos(lt.cone[1]), np.cos(lt.cone[0])
    return rows


@numba.njit(cache=True, error_model="numpy", nogil=True)
def cast(origins, rays, angles, shell, blocks, lights, ambient, shadow, shadow_frame, shadow_light):
    """Cast rays [3, N] (unit, world) from origins [3, N] through pixels ``angles`` [N] rad wide.

    ``shell``, ``blocks``: :func:`pack_room`; ``lights``: :func:`pack_lights`; ``ambient``:
    the ambient light's luma; ``shadow`` [H, W] float32 coverage of the body's shadow on
    floor cells (``shadow_frame``: float32 origin x, y of cell (0, 0)'s centre and the cell
    size, m) from light ``shadow_light`` (-1: no shadow).

    Returns per ray: the distance t to the hit (m; inf: none), surface id (int32; -1: the ray
    meets nothing), texture coordinates u, v (m), the pixel's footprint on the surface (m:
    ``t * angle / max(|n.d|, 0.05)``) and the irradiance (luma), float32 (0 where nothing
    is met).
    """
    n = rays.shape[1]
    t_out_ = np.full(n, np.inf, np.float32)
    surface = np.full(n, NO_HIT, np.int32)
    u_out = np.zeros(n, np.float32)
    v_out = np.zeros(n, np.float32)
    foot = np.zeros(n, np.float32)
    light = np.zeros(n, np.float32)
    inf = np.float32(np.inf)
    zero, one = np.float32(0.0), np.float32(1.0)
    cx, cy, c, s = shell[0], shell[1], shell[2], shell[3]
    e0, e1, e2, e3, height = shell[4], shell[5], shell[6], shell[7], shell[8]
    ceiling = shell[9] > 0.5
    wall_bits = int(shell[10])
    for i in range(n):
        ox, oy, oz = origins[0, i], origins[1, i], origins[2, i]
        dx, dy, dz = rays[0, i], rays[1, i], rays[2, i]
        best, sid, axis = inf, NO_HIT, 0
        if dz < np.float32(-1e-6):
            best, sid = -oz / dz, FLOOR
        rx, ry = c * (ox - cx) + s * (oy - cy), c * (oy - cy) - s * (ox - cx)
        rdx, rdy = c * dx + s * dy, c * dy - s * dx
        if ceiling and dz > np.float32(1e-6):
            t = (height - oz) / dz
            if (
                abs(rx + t * rdx - (e0 - e1) / 2) <= (e0 + e1) / 2
                and abs(ry + t * rdy - (e2 - e3) / 2) <= (e2 + e3) / 2
                and t < best
            ):
                best, sid = t, CEILING
        for k in range(2):
            r, rd = (rx, rdx) if k == 0 else (ry, rdy)
            pos, neg = (e0, e1) if k == 0 else (e2, e3)
            if rd == 0:
                continue
            if rd > 0:
                t, present = (pos - r) / rd, (wall_bits >> (2 * k)) & 1
            else:
                t, present = (-neg - r) / rd, (wall_bits >> (2 * k + 1)) & 1
            z = oz + t * dz
            if present and t > 0 and z >= 0 and z <= height and t < best:
                best, sid = t, WALL_X + k
        for b in range(blocks.shape[0]):
            bc, bs = blocks[b, 2], blocks[b, 3]
            px, py = ox - blocks[b, 0], oy - blocks[b, 1]
            lo = (bc * px + bs * py, bc * py - bs * px, oz)
            ld = (bc * dx + bs * dy, bc * dy - bs * dx, dz)
            bounds = ((-blocks[b, 4], blocks[b, 4]), (-blocks[b, 5], blocks[b, 5]), (zero, blocks[b, 6]))
            t_in, t_out, entry = -inf, inf, 0
            for a in range(3):
                inv = one / ld[a]
                t1, t2 = (bounds[a][0] - lo[a]) * inv, (bounds[a][1] - lo[a]) * inv
                near, far = np.fmin(t1, t2), np.fmax(t1, t2)
                if near > t_in:
                    t_in, entry = near, a
                t_out = np.fmin(t_out, far)
            if t_in <= t_out and t_in > np.float32(1e-4) and t_in < best:
                best, sid, axis = t_in, 4 + b, entry
        if sid == NO_HIT:
            continue
        px, py, pz = ox + best * dx, oy + best * dy, oz + best * dz
        # normal (facing the ray) and texture coordinates
        if sid == FLOOR or sid == CEILING:
            nx, ny, nz = zero, zero, (one if sid == FLOOR else -one)
            u, v = px, py
        elif sid == WALL_X or sid == WALL_Y:
            sign = -np.sign(rdx if sid == WALL_X else rdy)
            lx, ly = (sign, zero) if sid == WALL_X else (zero, sign)
            nx, ny, nz = c * lx - s * ly, c * ly + s * lx, zero
            qx, qy = c * (px - cx) + s * (py - cy), c * (py - cy) - s * (px - cx)
            u, v = (qy if sid == WALL_X else qx), pz
        else:
            b = sid - 4
            bc, bs = blocks[b, 2], blocks[b, 3]
            qx = bc * (px - blocks[b, 0]) + bs * (py - blocks[b, 1])
            qy = bc * (py - blocks[b, 1]) - bs * (px - blocks[b, 0])
            lx = -np.sign(bc * dx + bs * dy) if axis == 0 else zero
            ly = -np.sign(bc * dy - bs * dx) if axis == 1 else zero
            nx, ny, nz = bc * lx - bs * ly, bc * ly + bs * lx, (one if axis == 2 else zero)
            u = qy if axis == 0 else qx
            v = qy if axis == 2 else pz
        facing = max(abs(nx * dx + ny * dy + nz * dz), np.float32(0.05))
        e = ambient
        for k in range(lights.shape[0]):
            kind, energy = int(lights[k, 0]), lights[k, 1]
            if kind == 0:  # directional
                lx, ly, lz = -lights[k, 2], -lights[k, 3], -lights[k, 4]
                scale = one
            else:
                lx, ly, lz = lights[k, 5] - px, lights[k, 6] - py, lights[k, 7] - pz
                dist2 = max(lx * lx + ly * ly + lz * lz, np.float32(1e-4))
                root = np.sqrt(dist2)
                lx, ly, lz = lx / root, ly / root, lz / root
                scale = one / dist2
                if kind == 2:  # spot
                    cos = -(lx * lights[k, 2] + ly * lights[k, 3] + lz * lights[k, 4])
                    lo_c, hi_c = lights[k, 8], lights[k, 9]
                    x = min(max((cos - lo_c) / max(hi_c - lo_c, np.float32(1e-6)), zero), one)
                    scale *= x * x * (np.float32(3.0) - np.float32(2.0) * x)
            lambert = max(nx * lx + ny * ly + nz * lz, zero)
            if k == shadow_light and sid == FLOOR:
                lambert *= one - _bilinear(
                    shadow, (px - shadow_frame[0]) / shadow_frame[2], (py - shadow_frame[1]) / shadow_frame[2]
                )
            e += energy * scale * lambert
        t_out_[i], surface[i] = best, sid
        u_out[i], v_out[i] = u, v
        foot[i] = best * angles[i] / facing
        light[i] = e
    return t_out_, surface, u_out, v_out, foot, light


@numba.njit(cache=True, inline="always")
def _bilinear(image, x, y):
    """``image`` [H, W] at pixel coordinates (x, y) (centres at integers), 0 outside."""
    h, w = image.shape
    x0, y0 = int(np.floor(x)), int(np.floor(y))
    fx, fy = np.float32(x - x0), np.float32(y - y0)
    total = np.float32(0.0)
    for j, wy in ((y0, np.float32(1.0) - fy), (y0 + 1, fy)):
        for i, wx in ((x0, np.float32(1.0) - fx), (x0 + 1, fx)):
            if 0 <= j < h and 0 <= i < w:
                total += wx * wy * image[j, i]
    return total


# ------------------------------------------------------------------ the body's shadow
@numba.njit(cache=True, nogil=True)
def project_to_floor(vertices, directional, light, at_x, at_y, reach):
    """Every other vertex of ``vertices`` [V, 3] (world, m) above the floor, projected along
    the light onto it: along ``light`` (direction, pointing down) if ``directional``, else
    from the point ``light``. Returns the floor points [M, 2] float64 within ``reach`` (m)
    of (at_x, at_y); arithmetic in float64."""
    out = np.empty((vertices.shape[0] // 2 + 1, 2))
    m = 0
    for i in range(0, vertices.shape[0], 2):
        x, y, z = np.float64(vertices[i, 0]), np.float64(vertices[i, 1]), np.float64(vertices[i, 2])
        if not z > 0.0:
            continue
        if directional:
            s = z / light[2]
            fx, fy = x - s * light[0], y - s * light[1]
        else:
            s = light[2] / (light[2] - z)
            fx, fy = light[0] + (x - light[0]) * s, light[1] + (y - light[1]) * s
        if np.sqrt((fx - at_x) ** 2 + (fy - at_y) ** 2) < reach:
            out[m, 0], out[m, 1] = fx, fy
            m += 1
    return out[:m]


@numba.njit(cache=True, nogil=True)
def splat(grid, points, origin_x, origin_y, cell):
    """Set the cells of ``grid`` [H, W] uint8 (rows along y) that the floor points [M, 2]
    (m) fall in to 255: cell (r, c) is centred at ``origin + (c, r) * cell``."""
    for i in range(points.shape[0]):
        c = int(np.rint((points[i, 0] - origin_x) / cell))
        r = int(np.rint((points[i, 1] - origin_y) / cell))
        grid[r, c] = 255


def warm_up() -> None:
    """Load (or, the first time after an install, compile: seconds) the compiled loops of the
    room and of the lattice noise, so that the first frame does not pay for it."""
    z = np.zeros(1, f32)
    lattice_hash(0, np.zeros(1, np.int64))
    value_noise_2d(z, z, 0)
    value_noise_3d(z, z, z, 0)
    rays = np.array([[0.0], [0.0], [-1.0]], f32)
    shell = np.array([0, 0, 1, 0, 1, 1, 1, 1, 2, 1, 15], f32)
    cast(
        rays * 0,
        rays,
        z,
        shell,
        np.zeros((0, 7), f32),
        np.zeros((0, 12), f32),
        f32(0),
        np.zeros((1, 1), f32),
        np.ones(3, f32),
        -1,
    )
    splat(
        np.zeros((1, 1), np.uint8),
        project_to_floor(np.ones((2, 3), f32), True, np.array([0.0, 0.0, -1.0]), 0.0, 0.0, 8.0),
        1.0,
        1.0,
        1.0,
    )
