"""Per-vertex lighting in OpenGL's vertex shader (Gouraud): Lambert diffuse + Blinn-Phong highlights.

The body's vertices carry their normal, albedo and specular weight; the
lights are uniforms; the vertex shader lights every vertex it draws and the
rasteriser interpolates the lit colours (no per-pixel shading: on a software
rasteriser pyrender's per-pixel PBR shader would cost several times more, and
between vertices about 1 cm apart on the body per-vertex lighting is invisible
at the dataset's 160x120). No shadows. So lighting is part of drawing a tile
(it runs inside the draw, on the GPU where there is one).

All in linear RGB, world frame (the body is drawn with an identity model
matrix); ``colour = albedo * (ambient + sum_l E_l max(n.l, 0)) + specular *
sum_l E_l (n.h)^shininess`` (the highlight only where ``n.l > 0``), clamped to
[0, 1], with ``E_l`` the light's colour times intensity, attenuated by
``1 / max(d^2, 1e-4)`` (point, spot; d in m) and, for spots, by
``smoothstep(cos outer, cos inner, cos angle)``; ``h`` is the half vector
between the light and the eye (the headset). The fragment shader writes the
lit colour's luma (the cameras are monochrome) and the body's coverage.

It also writes each fragment's body segment into the target's second colour
attachment (:mod:`.gl_targets`): the vertex's segment (SMPL-24 joint index)
arrives in the first texture-coordinate attribute and leaves the vertex
shader as ``(segment + 1) / 255`` through a ``flat`` varying, so a triangle
carries one segment, its provoking vertex's: OpenGL's default, the last of its
three. (The backend sorts and culls faces by their *first* vertex's part; a
triangle whose vertices lie in two segments lies on their border, where
either is right. Making the first vertex provoking, ``glProvokingVertex``,
would change the images: llvmpipe sets up every varying's plane equation from
the provoking vertex, and the lit colour's then rounds differently, by one
grey level in a few pixels a frame.) The 8-bit channel reads back as
``segment + 1`` exactly (0: no body).

:class:`BodyProgramCache` hands pyrender this program in place of its FLAT
one (``RenderFlags.FLAT``), and :func:`light_uniforms` packs a scene's lights.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..randomize.colour import LUMA_WEIGHTS
from .platform import configure_platform
from .scene import LIGHT_KINDS, Light

configure_platform()  # before pyrender imports OpenGL
from pyrender.shader_program import ShaderProgram, ShaderProgramCache

MAX_LIGHTS = 8

VERTEX_SHADER = """#version 330 core
layout(location = 0) in vec3 position;
layout(location = NORMAL_LOC) in vec3 normal;
layout(location = TEXCOORD_0_LOC) in vec2 texcoord_0;  // body segment (x; y unused)
layout(location = COLOR_0_LOC) in vec4 color_0;  // albedo (rgb), specular weight (a)
layout(location = INST_M_LOC) in mat4 inst_m;

uniform mat4 M;
uniform mat4 V;
uniform mat4 P;
uniform vec3 ambient;
uniform vec3 eye;
uniform float shininess;
uniform int n_lights;
uniform int light_kind[MAX_LIGHTS];  // 0 directional, 1 point, 2 spot
uniform vec3 light_energy[MAX_LIGHTS];  // colour * intensity
uniform vec3 light_direction[MAX_LIGHTS];  // unit, the way the light travels
uniform vec3 light_position[MAX_LIGHTS];  // m
uniform vec2 light_cone[MAX_LIGHTS];  // cos(outer), cos(inner)

out vec4 lit_colour;
flat out float segment_code;  // (segment + 1) / 255: the 8-bit target stores segment + 1

void main()
{
    segment_code = (texcoord_0.x + 1.0) / 255.0;
    vec4 world = M * inst_m * vec4(position, 1.0);
    gl_Position = P * V * world;
    vec3 p = world.xyz;
    vec3 n = normal;
    vec3 view = normalize(eye - p);
    vec3 diffuse = ambient;
    vec3 highlight = vec3(0.0);
    for (int i = 0; i < n_lights; ++i) {
        vec3 to_light;
        float scale = 1.0;
        if (light_kind[i] == 0) {
            to_light = -light_direction[i];
        } else {
            vec3 d = light_position[i] - p;
            float dist2 = max(dot(d, d), 1e-4);
            to_light = d / sqrt(dist2);
            scale = 1.0 / dist2;
            if (light_kind[i] == 2) {
                scale *= smoothstep(light_cone[i].x, light_cone[i].y, dot(-to_light, light_direction[i]));
            }
        }
        float ndotl = max(dot(n, to_light), 0.0) * scale;
        diffuse += ndotl * light_energy[i];
        if (ndotl > 0.0) {
            float ndoth = max(dot(n, normalize(to_light + view)), 0.0);
            highlight += pow(ndoth, shininess) * scale * light_energy[i];
        }
    }
    lit_colour = vec4(clamp(color_0.rgb * diffuse + color_0.a * highlight, 0.0, 1.0), 1.0);
}
"""

# The colour target is two-channel (see .gl_targets): the lit colour's luma, and coverage 1
# (the clear colour leaves 0 where no body is drawn). Luma is linear in the colour, so
# converting here, before anti-aliasing and resampling, gives what converting after would.
# The second output is the segment target (one channel; 0 where no body is drawn).
FRAGMENT_SHADER = f"""#version 330 core
in vec4 lit_colour;
flat in float segment_code;
layout(location = 0) out vec4 frag_color;
layout(location = 1) out vec4 frag_segment;
void main()
{{
    frag_color = vec4(dot(lit_colour.rgb, vec3{LUMA_WEIGHTS}), 1.0, 0.0, 1.0);
    frag_segment = vec4(segment_code, 0.0, 0.0, 1.0);
}}
"""


def light_uniforms(
    lights: tuple[Light, ...], ambient: tuple[float, float, float], eye: np.ndarray, shininess: float
) -> dict[str, np.ndarray | int | float]:
    """The shader's lighting uniforms (name -> value; arrays padded to :data:`MAX_LIGHTS`)."""
    if len(lights) > MAX_LIGHTS:
        raise ValueError(f"at most {MAX_LIGHTS} lights, got {len(lights)}")
    kind = np.zeros(MAX_LIGHTS, np.int32)
    energy, direction, position = (np.zeros((MAX_LIGHTS, 3), np.float32) for _ in range(3))
    cone = np.zeros((MAX_LIGHTS, 2), np.float32)
    for i, light in enumerate(lights):
        kind[i] = LIGHT_KINDS.index(light.kind)
        energy[i] = np.asarray(light.colour, np.float32) * np.float32(light.intensity)
        direction[i], position[i] = light.direction, light.position
        cone[i] = np.cos(light.cone[1]), np.cos(light.cone[0])
    return {
        "ambient": np.asarray(ambient, np.float32),
        "eye": np.asarray(eye, np.float32),
        "shininess": float(shininess),
        "n_lights": len(lights),
        "light_kind": kind,
        "light_energy": energy,
        "light_direction": direction,
        "light_position": position,
        "light_cone": cone,
    }


class _BodyProgram(ShaderProgram):
    """pyrender's shader program, with this module's sources instead of files."""

    _SOURCES: ClassVar[dict[str, str]] = {"vertex": VERTEX_SHADER, "fragment": FRAGMENT_SHADER}

    def _load(self, shader_filename: str) -> str:
        text = self._SOURCES[shader_filename]
        for name, value in {**self.defines, "MAX_LIGHTS": MAX_LIGHTS}.items():
            text = text.replace(name, str(value))
        return text


class BodyProgramCache(ShaderProgramCache):
    """pyrender's program cache, serving the lit-vertex program for ``RenderFlags.FLAT`` and
    setting the lighting uniforms (:meth:`set_lighting`) on it before pyrender draws."""

    def __init__(self) -> None:
        super().__init__()
        self._body: dict[tuple, _BodyProgram] = {}
        self._pending: dict[str, np.ndarray | int | float] | None = None

    def set_lighting(self, uniforms: dict[str, np.ndarray | int | float]) -> None:
        """Uniforms (see :func:`light_uniforms`) for the next draws."""
        self._pending = uniforms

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
        if self._pending is not None:
            _set_uniforms(program, self._pending)
            self._pending = None
        return program

    def clear(self) -> None:
        for program in self._body.values():
            program.delete()
        self._body = {}
        super().clear()


def _set_uniforms(program: ShaderProgram, uniforms: dict[str, np.ndarray | int | float]) -> None:
    """Set uniforms (scalars, vec3, arrays of int / vec2 / vec3) on ``program``."""
    from OpenGL import GL

    program._bind()
    pid = program._program_id
    for name, value in uniforms.items():
        loc = GL.glGetUniformLocation(pid, name)
        if loc == -1:
            continue  # optimised away
        if isinstance(value, int):
            GL.glUniform1i(loc, value)
        elif isinstance(value, float):
            GL.glUniform1f(loc, value)
        elif value.dtype == np.int32:
            GL.glUniform1iv(loc, value.size, value)
        elif value.ndim == 1:
            GL.glUniform3fv(loc, 1, value)
        else:
            (GL.glUniform2fv if value.shape[1] == 2 else GL.glUniform3fv)(loc, len(value), value)
    program._unbind()
