"""A scene mesh in OpenGL: drawn into the body's tiles, depth-tested with it (used by :mod:`.backend` only).

Call everything here with the backend's context current. One :class:`SceneDrawer` per scene
(:class:`~simxr_data.scene_mesh.SceneMesh`): per material a vertex array (positions and
texture coordinates, fixed; the lit colour of :mod:`.scene_lighting`, rewritten once per
frame), an index buffer and a mip-mapped texture. The backend draws the body first (with
pyrender, which clears the target) and then the scene into the same target with the same
projection, so each hides the other wherever it is nearer.

What the fragments write (see :mod:`.gl_targets`, three-channel colour): the luma of
``clamp(texture x lit colour)``, body coverage 0 and scene coverage 1; the body writes (luma,
1, 0). The segment target gets 0 (no body segment), so a joint behind the scene is not
drawn at its pixel and counts as occluded (:mod:`.labels`), and its depth test sees the
scene's depth.

Geometry is what a software rasteriser pays for (about 0.25 us a triangle on llvmpipe,
whether it lands on screen or not), so the faces are grouped into spatial chunks
(:data:`CHUNK_M` cubes of the scene frame) and each tile draws only the chunks whose
bounding sphere meets its frustum (:func:`.culling.in_frustum`), written to the front of the
index buffer: one draw call per material.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..randomize.colour import LUMA_WEIGHTS
from ..scene_mesh.model import SceneMesh, ScenePart
from .culling import in_frustum
from .gl_targets import texture_sampling
from .platform import configure_platform
from .scene_lighting import lights_in_scene, lit_vertex_colours

configure_platform()  # before anything imports OpenGL
from OpenGL import GL
from OpenGL.GL import shaders

CHUNK_M = 0.5
MAX_TEXTURE_PX = 4096

_VERTEX = """#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 lit;
layout(location = 2) in vec2 uv;
uniform mat4 PVM;
out vec3 v_lit;
out vec2 v_uv;
void main() {
    v_lit = lit;
    v_uv = uv;
    gl_Position = PVM * vec4(position, 1.0);
}
"""

_FRAGMENT = f"""#version 330 core
in vec3 v_lit;
in vec2 v_uv;
uniform sampler2D albedo;
layout(location = 0) out vec4 frag_color;    // luma, body coverage, scene coverage
layout(location = 1) out vec4 frag_segment;  // 0: no body segment
void main() {{
    vec3 c = clamp(ALBEDO v_lit, 0.0, 1.0);
    frag_color = vec4(dot(c, vec3({LUMA_WEIGHTS[0]}, {LUMA_WEIGHTS[1]}, {LUMA_WEIGHTS[2]})), 0.0, 1.0, 1.0);
    frag_segment = vec4(0.0);
}}
"""


def chunk_faces(part: ScenePart, size: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The part's faces sorted by chunk (the ``size`` cube holding the face's centroid) and
    the chunks' bounds: faces [F, 3], starts [C + 1] (chunk k: ``faces[starts[k]:starts[k + 1]]``),
    bounding-sphere centres [C, 3] and radii [C] (scene frame, m; spheres hold the chunk's
    vertices)."""
    tri = part.vertices[part.faces].astype(np.float64)
    cell = np.floor(tri.mean(axis=1) / size).astype(np.int64)
    _, key = np.unique(cell, axis=0, return_inverse=True)
    key = key.reshape(-1)
    order = np.argsort(key, kind="stable")
    faces, key = part.faces[order], key[order]
    starts = np.concatenate([[0], np.flatnonzero(np.diff(key)) + 1, [len(faces)]])
    lo = np.minimum.reduceat(tri[order].min(axis=1), starts[:-1])
    hi = np.maximum.reduceat(tri[order].max(axis=1), starts[:-1])
    return faces, starts, (lo + hi) / 2.0, np.linalg.norm(hi - lo, axis=1) / 2.0


class _PartBuffers:
    """One material's OpenGL objects and chunks."""

    def __init__(self, part: ScenePart, chunk: float):
        self.faces, self.starts, self.centres, self.radii = chunk_faces(part, chunk)
        self.faces = np.ascontiguousarray(self.faces, np.uint32)
        self.vertices_t = np.ascontiguousarray(part.vertices.T, np.float32)
        self.normals_t = np.ascontiguousarray(part.normals.T, np.float32)
        self.colours_t = np.ascontiguousarray(part.colours.T, np.float32)
        V = len(part.vertices)
        uv = part.uv if part.uv is not None else np.zeros((V, 2), np.float32)
        self.vao = int(GL.glGenVertexArrays(1))
        GL.glBindVertexArray(self.vao)
        self.buffers = [int(b) for b in GL.glGenBuffers(4)]
        for loc, (data, width) in enumerate(
            ((part.vertices, 3), (np.zeros((V, 3), np.float32), 3), (np.asarray(uv, np.float32), 2))
        ):
            data = np.ascontiguousarray(data, np.float32)
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.buffers[loc])
            GL.glBufferData(
                GL.GL_ARRAY_BUFFER, data.nbytes, data, GL.GL_DYNAMIC_DRAW if loc == 1 else GL.GL_STATIC_DRAW
            )
            GL.glEnableVertexAttribArray(loc)
            GL.glVertexAttribPointer(loc, width, GL.GL_FLOAT, GL.GL_FALSE, 0, None)
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, self.buffers[3])
        GL.glBufferData(GL.GL_ELEMENT_ARRAY_BUFFER, self.faces.nbytes, self.faces, GL.GL_DYNAMIC_DRAW)
        GL.glBindVertexArray(0)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
        self.textured = part.uv is not None and part.texture is not None
        self.texture = _texture(part.texture if self.textured else None)
        self.drawn = np.ones(len(self.radii), bool)  # chunks at the front of the index buffer now
        self.count = self.faces.size
        self.lit: np.ndarray | None = None

    def select(self, visible: np.ndarray) -> int:
        """Put the visible chunks' faces at the front of the index buffer; index count."""
        if not (visible == self.drawn).all():
            s = self.starts
            faces = np.concatenate([self.faces[s[k] : s[k + 1]] for k in np.flatnonzero(visible)] or [self.faces[:0]])
            if faces.size:
                GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, self.buffers[3])
                GL.glBufferSubData(GL.GL_ELEMENT_ARRAY_BUFFER, 0, faces.nbytes, faces)
            self.drawn, self.count = visible.copy(), faces.size
        return self.count

    def delete(self) -> None:
        GL.glDeleteBuffers(len(self.buffers), self.buffers)
        GL.glDeleteVertexArrays(1, [self.vao])
        GL.glDeleteTextures(1, [self.texture])


def _texture(image: np.ndarray | None) -> int:
    """A mip-mapped, repeating RGB8 texture of ``image`` [H, W, 3] uint8 (rows top first;
    None: one white texel)."""
    if image is None:
        image = np.full((1, 1, 3), 255, np.uint8)
    h, w = image.shape[:2]
    if max(h, w) > MAX_TEXTURE_PX:
        f = MAX_TEXTURE_PX / max(h, w)
        image = cv2.resize(image, (max(1, round(w * f)), max(1, round(h * f))), interpolation=cv2.INTER_AREA)
    data = np.ascontiguousarray(image[::-1])  # OpenGL's first row is the bottom one (v = 0)
    tex = int(GL.glGenTextures(1))
    GL.glBindTexture(GL.GL_TEXTURE_2D, tex)
    GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
    GL.glTexImage2D(
        GL.GL_TEXTURE_2D, 0, GL.GL_RGB8, data.shape[1], data.shape[0], 0, GL.GL_RGB, GL.GL_UNSIGNED_BYTE, data
    )
    GL.glGenerateMipmap(GL.GL_TEXTURE_2D)
    texture_sampling(GL.GL_LINEAR_MIPMAP_LINEAR, GL.GL_REPEAT)
    GL.glBindTexture(GL.GL_TEXTURE_2D, 0)
    return tex


def _program(textured: bool) -> tuple[int, int]:
    """The scene program (with or without the albedo texture) and its PVM uniform's location."""
    fragment = _FRAGMENT.replace("ALBEDO", "texture(albedo, v_uv).rgb *" if textured else "")
    program = shaders.compileProgram(
        shaders.compileShader(_VERTEX, GL.GL_VERTEX_SHADER), shaders.compileShader(fragment, GL.GL_FRAGMENT_SHADER)
    )
    GL.glUseProgram(program)
    GL.glUniform1i(GL.glGetUniformLocation(program, "albedo"), 0)
    GL.glUseProgram(0)
    return program, GL.glGetUniformLocation(program, "PVM")


class SceneDrawer:
    """Draws one scene mesh (see the module doc); made by the backend with its context current."""

    def __init__(self, scene: SceneMesh, chunk: float = CHUNK_M):
        self.name = scene.name
        # untextured parts skip the texture lookup (a tenth of a tile's cost on llvmpipe)
        self._programs = {textured: _program(textured) for textured in (False, True)}
        self._parts = [_PartBuffers(p, chunk) for p in scene.parts]
        self.T_world_scene = np.eye(4)
        self._dirty = False

    def set_frame(self, T_world_scene, lights, ambient, eye, tint) -> None:
        """This frame's placement (4x4 scene -> world), lights (world), ambient (linear RGB),
        eye (world, m) and albedo tint (linear RGB factors): the vertices are lit here, the
        colours uploaded at the next draw."""
        self.T_world_scene = np.asarray(T_world_scene, np.float64)
        R, t = self.T_world_scene[:3, :3], self.T_world_scene[:3, 3]
        scene_lights = lights_in_scene(tuple(lights), self.T_world_scene)
        eye_s = R.T @ (np.asarray(eye, float) - t)
        for p in self._parts:
            p.lit = lit_vertex_colours(p.vertices_t, p.normals_t, p.colours_t, scene_lights, ambient, eye_s, tint)
        self._dirty = True

    def _upload(self) -> None:
        for p in self._parts:
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, p.buffers[1])
            GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, p.lit.nbytes, p.lit)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
        self._dirty = False

    def draw(self, PV: np.ndarray, T_world_tile: np.ndarray, size, intrinsics, znear: float) -> bool:
        """Draw the chunks the tile sees into the bound framebuffer (depth-tested against what
        is there); ``PV`` the tile's 4x4 projection x view (OpenGL). Whether anything was drawn."""
        if self._dirty:
            self._upload()
        R, t = T_world_tile[:3, :3], T_world_tile[:3, 3]
        Rs, ts = self.T_world_scene[:3, :3], self.T_world_scene[:3, 3]
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glDepthFunc(GL.GL_LESS)
        GL.glDepthMask(GL.GL_TRUE)
        GL.glDisable(GL.GL_BLEND)
        GL.glDisable(GL.GL_CULL_FACE)
        PVM = (PV @ self.T_world_scene).astype(np.float32)
        GL.glActiveTexture(GL.GL_TEXTURE0)
        drew = False
        for p in self._parts:
            centres = ((p.centres @ Rs.T + ts) - t) @ R  # chunk centres in the tile's frame
            GL.glBindVertexArray(p.vao)  # its index buffer is the one select() rewrites
            count = p.select(in_frustum(centres, p.radii, size, intrinsics, znear))
            if not count:
                continue
            program, pvm = self._programs[p.textured]
            GL.glUseProgram(program)
            GL.glUniformMatrix4fv(pvm, 1, GL.GL_TRUE, PVM)
            GL.glBindTexture(GL.GL_TEXTURE_2D, p.texture)
            GL.glDrawElements(GL.GL_TRIANGLES, count, GL.GL_UNSIGNED_INT, None)
            drew = True
        GL.glBindVertexArray(0)
        GL.glBindTexture(GL.GL_TEXTURE_2D, 0)
        GL.glUseProgram(0)
        return drew

    def delete(self) -> None:
        for p in self._parts:
            p.delete()
        for program, _ in self._programs.values():
            GL.glDeleteProgram(program)
