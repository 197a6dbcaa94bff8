"""Per-vertex lighting (Gouraud): Lambert diffuse + Blinn-Phong highlights, lit once per frame.

The body is lit on the CPU, once per frame, at its vertices
(:func:`vertex_luma`); every tile of every camera then draws the same lit
vertices, and the rasteriser only interpolates their luma (no per-pixel
shading: between vertices about 1 cm apart on the body per-vertex lighting is
invisible at the dataset's 160x120). Lighting in the vertex shader instead
would repeat it for every drawn tile, two to three a frame, and on a software
rasteriser (Mesa's llvmpipe) it cost about 3 ms a tile, most of a tile's
vertex work. No shadows on the body.

All in linear RGB, world frame; ``colour = albedo * (ambient + sum_l E_l max(n.l,
0)) + specular * sum_l E_l (n.h)^shininess`` (the highlight only where ``n.l >
0``), clamped to [0, 1] per channel, then its luma (the cameras are
monochrome; luma is linear in the colour, so interpolating luma between vertices
gives what interpolating the colour would). ``E_l`` is the light's colour
times intensity, attenuated by ``1 / max(d^2, 1e-4)`` (point, spot; d in m)
and, for spots, by ``smoothstep(cos outer, cos inner, cos angle)``; ``h`` is
the half vector between the light and the eye (the headset).

The program (:data:`VERTEX_SHADER`, :data:`FRAGMENT_SHADER`) transforms the
vertices and passes their luma (the second texture coordinate) to the
fragments, which write it with the body's coverage. It also writes each
fragment's body segment into the target's second colour attachment
(:mod:`.gl_targets`): the vertex's segment (SMPL-24 joint index) arrives as the
first texture coordinate and leaves the vertex shader as ``(segment
+ 1) / 255`` through a ``flat`` varying, so a triangle carries one segment, its
provoking vertex's: OpenGL's default, the last of its three. (The backend sorts
and culls faces by their *first* vertex's part; a triangle whose vertices lie
in two segments lies on their border, where either is right.) The 8-bit
channel reads back as ``segment + 1`` exactly (0: no body).

:class:`BodyProgramCache` hands pyrender this program in place of its FLAT
one (``RenderFlags.FLAT``).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..randomize.colour import LUMA_WEIGHTS
from ..scene.description import Light
from .platform import configure_platform

configure_platform()  # before pyrender imports OpenGL
from pyrender.shader_program import ShaderProgram, ShaderProgramCache

VERTEX_SHADER = """#version 330 core
layout(location = 0) in vec3 position;
layout(location = TEXCOORD_0_LOC) in vec2 texcoord_0;  // body segment (x), lit luma (y)
layout(location = INST_M_LOC) in mat4 inst_m;

uniform mat4 M;
uniform mat4 V;
uniform mat4 P;

out float luma;
flat out float segment_code;  // (segment + 1) / 255: the 8-bit target stores segment + 1

void main()
{
    segment_code = (texcoord_0.x + 1.0) / 255.0;
    gl_Position = P * V * M * inst_m * vec4(position, 1.0);
    luma = texcoord_0.y;
}
"""

# The colour target is two-channel (see .gl_targets): the luma, and coverage 1 (the clear
# colour leaves 0 where no body is drawn). The second output is the segment target (one
# channel; 0 where no body is drawn).
FRAGMENT_SHADER = """#version 330 core
in float luma;
flat in float segment_code;
layout(location = 0) out vec4 frag_color;
layout(location = 1) out vec4 frag_segment;
void main()
{
    frag_color = vec4(luma, 1.0, 0.0, 1.0);
    frag_segment = vec4(segment_code, 0.0, 0.0, 1.0);
}
"""

f32 = np.float32


def vertex_luma(
    vertices: np.ndarray,
    normals: np.ndarray,
    albedo: np.ndarray,
    specular: np.ndarray | None,
    lights: tuple[Light, ...],
    ambient: tuple[float, float, float],
    eye: np.ndarray,
    shininess: float = 20.0,
) -> np.ndarray:
    """The lit luma [V] float32 in [0, 1] of vertices [V, 3] (world, m) with unit normals
    [V, 3], linear RGB albedo [V, 3], specular weights [V] (None: 0), seen from ``eye``
    (world, m), under ``lights`` and the ambient light (linear RGB); the formula is the
    module's."""
    # rows of [3, V] arrays: every operation runs over one contiguous coordinate
    p = np.ascontiguousarray(np.asarray(vertices, f32).T)
    n = np.ascontiguousarray(np.asarray(normals, f32).T)
    diffuse = np.empty_like(p)
    diffuse[:] = np.asarray(ambient, f32)[:, None]
    highlight = np.zeros_like(p)
    view = np.asarray(eye, f32)[:, None] - p
    view *= f32(1.0) / (np.sqrt(_dot(view, view)) + f32(1e-12))
    for light in lights:
        energy = (np.asarray(light.colour, f32) * f32(light.intensity))[:, None]
        if light.kind == "directional":
            to_light = -np.asarray(light.direction, f32)[:, None]
            scale = None
        else:
            to_light = np.asarray(light.position, f32)[:, None] - p
            inv2 = f32(1.0) / np.maximum(_dot(to_light, to_light), f32(1e-4))
            to_light *= np.sqrt(inv2)
            scale = inv2
            if light.kind == "spot":
                lo, hi = np.cos(light.cone[1]), np.cos(light.cone[0])
                t = -_dot(to_light, np.asarray(light.direction, f32)[:, None])
                t -= f32(lo)
                t *= f32(1.0 / max(hi - lo, 1e-6))
                np.clip(t, 0.0, 1.0, out=t)
                scale = scale * (t * t * (f32(3.0) - f32(2.0) * t))
        ndotl = np.maximum(_dot(n, to_light), f32(0.0))
        if scale is not None:
            ndotl *= scale
        diffuse += ndotl * energy
        if specular is not None:
            h = to_light + view
            ndoth = np.maximum(_dot(n, h), f32(0.0)) / (np.sqrt(_dot(h, h)) + f32(1e-12))
            gain = np.where(ndotl > 0, ndoth ** f32(shininess), f32(0.0))
            if scale is not None:
                gain *= scale
            highlight += gain * energy
    colour = np.ascontiguousarray(np.asarray(albedo, f32).T) * diffuse
    if specular is not None:
        colour += np.asarray(specular, f32)[None] * highlight
    np.clip(colour, 0.0, 1.0, out=colour)
    w = [f32(c) for c in LUMA_WEIGHTS]
    return w[0] * colour[0] + w[1] * colour[1] + w[2] * colour[2]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-column dot products of [3, V] arrays (either may be [3, 1])."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class _BodyProgram(ShaderProgram):
    """pyrender's shader program, with this module's sources instead of files."""

    _SOURCES: ClassVar[dict[str, str]] = {"vertex": VERTEX_SHADER, "fragment": FRAGMENT_SHADER}

    def _load(self, shader_filename: str) -> str:
        text = self._SOURCES[shader_filename]
        for name, value in self.defines.items():
            text = text.replace(name, str(value))
        return text


class BodyProgramCache(ShaderProgramCache):
    """pyrender's program cache, serving the body program for ``RenderFlags.FLAT``."""

    def __init__(self) -> None:
        super().__init__()
        self._body: dict[tuple, _BodyProgram] = {}

    def get_program(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None):
        if vertex_shader != "flat.vert":
            return super().get_program(vertex_shader, fragment_shader, geometry_shader, defines)
        defines = dict(defines or {})
        key = tuple(sorted(defines.items()))
        if key not in self._body:
            self._body[key] = _BodyProgram("vertex", "fragment", defines=defines)
        program = self._body[key]
        if not program._in_context():
            program._add_to_context()
        return program

    def clear(self) -> None:
        for program in self._body.values():
            program.delete()
        self._body = {}
        super().clear()
