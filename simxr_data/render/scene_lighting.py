"""The lit colour of a scene mesh's vertices: Lambert from the frame's lights, once per frame, on the CPU.

As the body (:mod:`.shading`), a scene is lit at its vertices once per frame and every tile
draws the same lit vertices; unlike the body its albedo may be a texture, so what is lit
here is the vertex colour (material colour x vertex colour x the frame's tint) times the
irradiance ``ambient + sum_l E_l max(n.l, 0)`` in linear RGB, and the fragment program
multiplies in the texture and takes the luma (:mod:`.scene_gl`). ``E_l`` as in
:mod:`.shading` (colour x intensity; 1/d^2 and the spot cone for point and spot lights).
Scans' faces have no reliable side, so surfaces are two-sided: each normal is turned
towards the eye (the headset) before lighting. No shadows (the body casts none on the
scene, and the scene none on the body).

Everything in the scene's own frame: the lights and the eye are moved into it by the
inverse of ``T_world_scene``, so the scene's vertices never move.
"""

from __future__ import annotations

import numpy as np

from ..scene.description import Light

f32 = np.float32


def lights_in_scene(lights: tuple[Light, ...], T_world_scene: np.ndarray) -> tuple[Light, ...]:
    """``lights`` (world) in the scene's frame."""
    R, t = T_world_scene[:3, :3], T_world_scene[:3, 3]
    out = []
    for light in lights:
        d = tuple(float(v) for v in R.T @ np.asarray(light.direction, float))
        p = tuple(float(v) for v in R.T @ (np.asarray(light.position, float) - t))
        out.append(Light(light.kind, light.colour, light.intensity, d, p, light.cone))
    return tuple(out)


def lit_vertex_colours(
    vertices_t: np.ndarray,
    normals_t: np.ndarray,
    colours_t: np.ndarray,
    lights: tuple[Light, ...],
    ambient: tuple[float, float, float],
    eye: np.ndarray,
    tint: tuple[float, float, float],
) -> np.ndarray:
    """Lit linear RGB [V, 3] float32 (not clamped: the texture multiplies it first) of vertices
    [3, V], unit normals [3, V] and colours [3, V] (float32, rows per coordinate; scene frame),
    seen from ``eye`` (scene frame, m), under ``lights`` (scene frame) and the ambient light."""
    p, n = vertices_t, normals_t
    view = np.asarray(eye, f32)[:, None] - p
    facing = p[0] * 0
    facing[:] = view[0] * n[0] + view[1] * n[1] + view[2] * n[2]
    sign = np.where(facing < 0, f32(-1.0), f32(1.0))
    irradiance = np.empty_like(p)
    irradiance[:] = np.asarray(ambient, f32)[:, None]
    for light in lights:
        energy = (np.asarray(light.colour, f32) * f32(light.intensity))[:, None]
        if light.kind == "directional":
            d = -np.asarray(light.direction, f32)
            ndotl = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) * sign
        else:
            to_light = np.asarray(light.position, f32)[:, None] - p
            inv2 = f32(1.0) / np.maximum(_dot(to_light, to_light), f32(1e-4))
            ndotl = _dot(n, to_light) * sign * np.sqrt(inv2) * inv2
            if light.kind == "spot":
                lo, hi = np.cos(light.cone[1]), np.cos(light.cone[0])
                t = -_dot(to_light, np.asarray(light.direction, f32)[:, None]) * np.sqrt(inv2)
                t = np.clip((t - f32(lo)) * f32(1.0 / max(hi - lo, 1e-6)), 0.0, 1.0)
                ndotl *= t * t * (f32(3.0) - f32(2.0) * t)
        np.maximum(ndotl, f32(0.0), out=ndotl)
        irradiance += ndotl * energy
    irradiance *= colours_t
    irradiance *= np.asarray(tint, f32)[:, None]
    return np.ascontiguousarray(irradiance.T)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
