"""Per-vertex lighting on the CPU (Gouraud): Lambert diffuse + Blinn-Phong highlights.

The rasteriser then only interpolates the lit colours (pyrender's FLAT mode),
which on a software rasteriser is several times faster than its per-pixel PBR
shader, at the cost of per-vertex rather than per-pixel lighting (about 1 cm
between vertices on the body; invisible at the dataset's 160x120). No shadows.

All in linear RGB; ``colour = albedo * (ambient + sum_l E_l max(n.l, 0)) +
specular * sum_l E_l (n.h)^shininess``, with ``E_l`` the light's colour times
intensity, attenuated by 1/d^2 (point, spot) and the spot cone.
"""

from __future__ import annotations

import numpy as np

from .scene import Light, Surface


def _smoothstep(edge0: float, edge1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - edge0) / max(edge1 - edge0, 1e-6), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def shade_vertices(
    vertices: np.ndarray,
    normals: np.ndarray,
    surface: Surface,
    lights: tuple[Light, ...],
    ambient: tuple[float, float, float],
    eye: np.ndarray,
) -> np.ndarray:
    """Lit vertex colours [V, 3] float32 in [0, 1] (world frame positions in metres)."""
    n = normals.astype(np.float32, copy=False)
    diffuse = np.broadcast_to(np.asarray(ambient, np.float32), n.shape).copy()
    highlight = np.zeros_like(diffuse)
    view = np.asarray(eye, np.float32) - vertices
    view /= np.linalg.norm(view, axis=1, keepdims=True) + 1e-9
    for light in lights:
        energy = np.asarray(light.colour, np.float32) * np.float32(light.intensity)
        if light.kind == "directional":
            to_light = np.broadcast_to(-np.asarray(light.direction, np.float32), n.shape)
            scale = np.ones(len(n), np.float32)
        else:
            d = np.asarray(light.position, np.float32) - vertices
            dist2 = np.maximum(np.einsum("vi,vi->v", d, d), 1e-4)
            to_light = d / np.sqrt(dist2)[:, None]
            scale = 1.0 / dist2
            if light.kind == "spot":
                cos_angle = -to_light @ np.asarray(light.direction, np.float32)
                inner, outer = light.cone
                scale = scale * _smoothstep(np.cos(outer), np.cos(inner), cos_angle)
        ndotl = np.clip(np.einsum("vi,vi->v", n, to_light), 0.0, None) * scale
        diffuse += ndotl[:, None] * energy
        half = to_light + view
        half /= np.linalg.norm(half, axis=1, keepdims=True) + 1e-9
        ndoth = np.clip(np.einsum("vi,vi->v", n, half), 0.0, None)
        lit = ndotl > 0
        highlight[lit] += (ndoth[lit] ** surface.shininess * scale[lit])[:, None] * energy
    out = surface.albedo * diffuse + surface.specular[:, None] * highlight
    return np.clip(out, 0.0, 1.0).astype(np.float32)
