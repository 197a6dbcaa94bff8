"""The pyrender backend: draws the (pre-lit) body mesh into pinhole tiles.

The only module that touches pyrender/OpenGL. One :class:`PyrenderBackend`
per process (one OpenGL context; OSMesa here, EGL on GPU machines, see
:mod:`.platform`). The body is one mesh whose vertex buffer (positions, body
segment and lit luma) is overwritten in place every frame instead of
rebuilding the mesh; the body is lit before it is drawn, once per frame
(:func:`.shading.vertex_luma`), and tiles are drawn with pyrender's
``RenderFlags.FLAT`` path, whose program is replaced by the one of
:mod:`.shading`, so the rasteriser only transforms vertices and interpolates
their luma and depth.

Output is in OpenGL order: rows bottom-up, two channels per pixel - the lit
colour's luma and the body's coverage (255 on the body, 0 elsewhere) - and
*window* depth in [0, 1] (1 = nothing drawn); the lookup tables of
:mod:`.tiles` undo the row order, :meth:`linear_depth` the depth encoding.
Pixels are read straight into the caller's arrays.

Body segments: every fragment also writes the body segment of its triangle
(the segment of the triangle's provoking vertex, OpenGL's default: its last;
see :mod:`.shading`) into a second, 8-bit target of full tile size. It is never
filtered or read whole: :meth:`read_segments` reads small windows of it
around given pixels (the joints' pixels, for their labels) right after a tile
is drawn, as :meth:`read_depth` reads single depths; the colour read-back is
the same as without it.

The mesh's faces are grouped into parts (body segments); for each tile only
the parts whose bounding sphere meets the tile's frustum are drawn (their
faces written to the front of the index buffer, still one draw call), which
on a software rasteriser saves most of the cost of tiles that see little or
no body: geometry costs about the same whether triangles land on screen or
not, and every extra draw call costs llvmpipe about 1-2 ms.

Supersampled tiles (rendered denser than the stored image) can be box-filtered
inside OpenGL before they are read back (``resolve`` = 2, 4, ...; one draw,
:class:`.gl_targets.BoxResolve`): the read-back colour is then ``resolve``
times smaller each way, the area average ``cv2.INTER_AREA`` would give (within
the 8-bit filtering of the OpenGL implementation). On a GPU that filtering
costs nothing; on a CPU rasteriser (Mesa's llvmpipe, softpipe) it costs about
twice what reading the full tile and shrinking it with OpenCV does, so
there the backend reads full tiles and leaves the shrink to the caller
(``resolve_in_gl=None`` picks by the OpenGL renderer's name).
Depth stays at full size in the target framebuffer. Full-size colour is read
back only inside the rectangle the drawn parts' bounding spheres can cover
(:func:`.culling.footprint`) and zero-filled elsewhere; :meth:`render_into`
returns that rectangle, so the caller shrinks only it.

A scene mesh (:meth:`set_scene`, ``channels=3``) is drawn after the body into the same
target, depth-tested (:mod:`.scene_gl`): every tile is then drawn and read whole, and the
colour has a third channel, the scene's coverage.

Frames: tile poses are OpenCV camera frames (x right, y down, z forward) in
the world; pyrender's cameras look down -z with y up, so the pose handed to
pyrender is ``T_world_tile @ diag(1, -1, -1, 1)``.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from .culling import Rect, footprint, hull_view, in_frustum, union
from .gl_targets import COLOUR_FORMATS, SEGMENT_ATTACHMENT, BoxResolve, make_framebuffer
from .platform import configure_platform
from .scene_gl import SceneDrawer
from .shading import BodyProgramCache

if TYPE_CHECKING:
    from ..scene_mesh.model import SceneMesh

_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def sort_faces(faces: np.ndarray, part_of_vertex: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Faces sorted by part (a face belongs to its first vertex's part) and the part
    boundaries: part k's faces are ``faces[bounds[k]:bounds[k + 1]]``."""
    face_part = part_of_vertex[faces[:, 0]]
    order = np.argsort(face_part, kind="stable")
    counts = np.bincount(face_part, minlength=int(part_of_vertex.max()) + 1)
    return faces[order], np.concatenate([[0], np.cumsum(counts)])


def _edges(faces: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """The unique edges [E, 2] of ``faces`` [F, 3], as indices into ``vertices`` (the sorted
    vertex ids the faces use)."""
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return np.searchsorted(vertices, np.unique(e, axis=0)).astype(np.int64)


class PyrenderBackend:
    """Renders one body mesh into tiles of one fixed pixel size.

    Args:
        faces: [F, 3] triangle indices (counter-clockwise seen from outside).
        num_vertices: V.
        size: (width, height) of every tile (px).
        parts: [V] part id of each vertex (None: one part).
        segments: [V] body segment of each vertex, 0-254 (SMPL-24 joint index; None: all 0),
            what :meth:`read_segments` reads.
        znear, zfar: clip distances (m) along the tile axis.
        resolve: box-filter factor the caller wants the tiles shrunk by (a power of two
            dividing both sides of ``size``).
        resolve_in_gl: whether that box filter runs in OpenGL (then :attr:`resolve` is
            ``resolve``) or is left to the caller (:attr:`resolve` 1, full-size colour);
            None: in OpenGL unless the renderer runs on the CPU (:func:`is_software_renderer`).
        channels: colour channels, 2 (luma, body coverage) or 3 (and scene coverage, for
            :meth:`set_scene`).
    """

    def __init__(
        self,
        faces: np.ndarray,
        num_vertices: int,
        size: tuple[int, int],
        parts: np.ndarray | None = None,
        segments: np.ndarray | None = None,
        znear: float = 0.005,
        zfar: float = 50.0,
        resolve: int = 1,
        resolve_in_gl: bool | None = None,
        channels: int = 2,
    ):
        self.platform = configure_platform()
        self.channels = int(channels)
        self._pixel_format = COLOUR_FORMATS[self.channels][1]
        self._scene_drawer = None
        self._scene_drawers: dict = {}
        import pyrender

        self._pyrender = pyrender
        self.size = (int(size[0]), int(size[1]))
        self.znear, self.zfar = float(znear), float(zfar)
        self._context = _open_context(self.platform, self.size)
        self._target = make_framebuffer(
            self.size, depth=True, colour_texture=True, segments=True, channels=self.channels
        )
        self._renderer = _renderer_drawing_into(self._target, self.size)
        self._programs = BodyProgramCache()
        self._renderer._program_cache = self._programs
        self._scene = pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 0.0], ambient_light=[0.0, 0.0, 0.0])
        part_of = np.zeros(num_vertices, dtype=np.int64) if parts is None else np.asarray(parts)
        faces, self._bounds = sort_faces(np.asarray(faces, dtype=np.int64), part_of)
        self._faces = np.ascontiguousarray(faces, dtype=np.uint32)
        self._part_vertices = [np.unique(self._faces[a:b]) for a, b in zip(self._bounds[:-1], self._bounds[1:])]
        self._part_order = np.concatenate(self._part_vertices)
        self._part_edges = [
            _edges(self._faces[a:b], v) for a, b, v in zip(self._bounds[:-1], self._bounds[1:], self._part_vertices)
        ]
        counts = np.array([len(p) for p in self._part_vertices])
        self._part_used = np.flatnonzero(counts)  # parts with faces (empty ones are never drawn)
        self._part_bounds = np.concatenate([[0], np.cumsum(counts)])  # part k: [bounds[k], bounds[k + 1])
        self._part_starts = self._part_bounds[self._part_used]
        self._grouped = np.zeros((3, len(self._part_order)), np.float32)  # positions grouped by part, [3, V']
        self._centres = np.zeros((len(self._part_vertices), 3))
        self._radii = np.full(len(self._part_vertices), -np.inf)
        # per vertex: position (3), then segment and lit luma (as texture coordinates, 2):
        # pyrender's order of attributes in its one buffer
        self._interleaved = np.zeros((num_vertices, 5), dtype=np.float32)
        if segments is not None:
            seg = np.asarray(segments)
            if seg.shape != (num_vertices,) or seg.min() < 0 or seg.max() > 254:
                raise ValueError(f"segments: [{num_vertices}] ids in 0..254 expected")
            self._interleaved[:, 3] = seg
        self._primitive = pyrender.Primitive(
            positions=self._interleaved[:, :3].copy(),
            texcoord_0=self._interleaved[:, 3:5].copy(),
            indices=self._faces,
            material=pyrender.MetallicRoughnessMaterial(baseColorFactor=[1.0, 1.0, 1.0, 1.0]),
        )
        self._mesh = pyrender.Mesh([self._primitive])
        self._scene.add(self._mesh)
        self._drawn = tuple(range(len(self._part_vertices)))  # parts in the index buffer now
        self._camera = pyrender.IntrinsicsCamera(1.0, 1.0, 0.0, 0.0, znear=self.znear, zfar=self.zfar)
        self._camera_node = self._scene.add(self._camera)
        self._dirty = False
        self._blank = False  # whether the last tile had nothing to draw (and was not drawn)
        from OpenGL import GL

        self.renderer_name = GL.glGetString(GL.GL_RENDERER).decode(errors="replace")
        if resolve_in_gl is None:
            resolve_in_gl = not is_software_renderer(self.renderer_name)
        in_gl = resolve > 1 and resolve_in_gl
        self._resolve = BoxResolve(self._target, self.size, int(resolve), self.channels) if in_gl else None
        W, H = self.size
        #: full-size colour is read back only inside the body's footprint, a rectangle aligned to
        #: this (the caller's shrink factor where it divides the tile, so that shrinking the
        #: rectangle alone gives the tile's shrink exactly); 0 when colour is resolved in OpenGL
        #: and read whole (small, and GPUs read fast)
        self.crop_align = 0 if in_gl else (resolve if resolve > 1 and not W % resolve and not H % resolve else 1)
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)  # rows of two-channel pixels need not be 4-byte aligned

    @property
    def resolve(self) -> int:
        """Box-filter factor of the colour :meth:`render_into` writes (1: full size)."""
        return self._resolve.factor if self._resolve is not None else 1

    @property
    def colour_size(self) -> tuple[int, int]:
        """(width, height) of the colour :meth:`render_into` writes (``size / resolve``)."""
        return self.size[0] // self.resolve, self.size[1] // self.resolve

    # ------------------------------------------------------------ body
    def set_body(self, vertices: np.ndarray, luma: np.ndarray) -> None:
        """Posed vertices [V, 3] (world, m) and their lit luma [V] in [0, 1]
        (:func:`.shading.vertex_luma`)."""
        iv = self._interleaved
        iv[:, :3], iv[:, 4] = vertices, luma
        v = iv[self._part_order, :3]  # vertices grouped by part
        self._grouped[:] = v.T
        lo, hi = np.minimum.reduceat(v, self._part_starts), np.maximum.reduceat(v, self._part_starts)
        self._centres[self._part_used] = (lo + hi) / 2.0
        self._radii[self._part_used] = np.linalg.norm(hi - lo, axis=1) / 2.0
        self._dirty = True

    def _upload(self) -> None:
        """Overwrite the vertex buffer (pyrender keeps one interleaved VBO per primitive:
        positions, then TEXCOORD_0 for a primitive with neither normals nor tangents)."""
        prim = self._primitive
        if not prim._in_context():  # first draw: pyrender uploads the primitive's arrays
            prim.positions = self._interleaved[:, :3].copy()
            prim.texcoord_0 = self._interleaved[:, 3:5].copy()
            return
        from OpenGL import GL

        self._context.make_current()
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, prim._buffers[0])
        GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, self._interleaved.nbytes, self._interleaved)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)

    def _parts_in_view(
        self, T_world_tile: np.ndarray, intrinsics: tuple[float, float, float, float]
    ) -> tuple[tuple[int, ...], Rect | None]:
        """Parts that may show in the tile, and the pixel rectangle (top-left origin, aligned
        to :attr:`crop_align`) they can cover (None: no part). A part is tested by its
        bounding sphere; one whose sphere reaches the near plane (the head's holds the
        headset's cameras) by its vertices."""
        R, t = T_world_tile[:3, :3], T_world_tile[:3, 3]
        size, zn = self.size, self.znear
        centres = (self._centres - t) @ R
        inside = in_frustum(centres, self._radii, size, intrinsics, zn)
        close = inside & (centres[:, 2] - self._radii <= zn)
        rects = []
        for k in np.flatnonzero(close):
            a, b = self._part_bounds[k], self._part_bounds[k + 1]
            inside[k], rect = hull_view(
                self._grouped[:, a:b], self._part_edges[k], T_world_tile, size, intrinsics, zn, self.crop_align or 1
            )
            rects.append(rect)
        rect = (0, 0, *size)
        if self.crop_align:
            far = inside & ~close
            rects.append(footprint(centres[far], self._radii[far], size, intrinsics, zn, self.crop_align))
            rect = union(rects)
        return tuple(int(k) for k in np.flatnonzero(inside)), rect

    def _select(self, parts: tuple[int, ...]) -> None:
        """Put the faces of ``parts`` at the front of the index buffer (draw only those)."""
        self._mesh.is_visible = bool(parts)
        if not parts or parts == self._drawn or not self._primitive._in_context():
            return
        from OpenGL import GL

        b = self._bounds
        faces = np.concatenate([self._faces[b[k] : b[k + 1]] for k in parts])
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, self._primitive._buffers[2])
        GL.glBufferSubData(GL.GL_ELEMENT_ARRAY_BUFFER, 0, faces.nbytes, faces)
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, 0)
        self._primitive._indices = faces  # pyrender draws indices.size elements
        self._drawn = parts

    def set_scene(self, scene: SceneMesh | None) -> None:
        """Draw ``scene`` (a :class:`~simxr_data.scene_mesh.SceneMesh`; None: none) with the body
        from now on (its OpenGL objects made once per scene name and kept); needs ``channels=3``."""
        if scene is None:
            self._scene_drawer = None
            return
        if self.channels != 3:
            raise ValueError("a scene mesh needs a backend made with channels=3")
        if scene.name not in self._scene_drawers:
            self._context.make_current()
            self._scene_drawers[scene.name] = SceneDrawer(scene)
        self._scene_drawer = self._scene_drawers[scene.name]

    @property
    def scene_drawer(self):
        """The :class:`~.scene_gl.SceneDrawer` drawn with the body (None: none)."""
        return self._scene_drawer

    def _draw_scene(self, T_world_tile: np.ndarray, intrinsics, body_drawn: bool) -> None:
        """Draw the scene mesh into the target after the body (clearing it first if no body was
        drawn), with the body's projection."""
        from OpenGL import GL

        W, H = self.size
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self._target)
        GL.glViewport(0, 0, W, H)
        if not body_drawn:
            GL.glDepthMask(GL.GL_TRUE)
            GL.glClearColor(0.0, 0.0, 0.0, 0.0)
            GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        P = self._camera.get_projection_matrix(W, H)
        V = np.linalg.inv(T_world_tile @ _CV_TO_GL)
        self._scene_drawer.draw(P @ V, T_world_tile, self.size, intrinsics, self.znear)

    # ------------------------------------------------------------ drawing
    def render_into(
        self,
        T_world_tile: np.ndarray,
        intrinsics: tuple[float, float, float, float],
        colour: np.ndarray,
        depth: np.ndarray | None = None,
        zero_outside: bool = True,
    ) -> Rect | None:
        """Draw one tile into ``colour`` [h, w, 2] uint8 (luma, coverage; :attr:`colour_size`,
        box-filtered by :attr:`resolve`) and ``depth`` [H, W] float32 window depth (full
        size) if given, both C-contiguous, rows bottom-up. Intrinsics (fx, fy, cx, cy) in px
        with pixel centres at integers (top-left origin).

        Returns the rectangle (x0, y0, x1, y1) of ``colour``, in its own rows (bottom-up),
        outside which it is 0 (no body there; None: no body anywhere): on full-size reads
        only the body's footprint (:mod:`.culling`) is read back, and the rest is
        zero-filled unless ``zero_outside`` is False (then it is left as it was, for a
        caller that reads only the rectangle)."""
        self._context.make_current()
        if self._dirty:
            self._upload()
            self._dirty = False
        fx, fy, cx, cy = intrinsics
        cam = self._camera
        # pyrender's IntrinsicsCamera puts pixel centres at half-integers; ours are at integers
        cam.fx, cam.fy, cam.cx, cam.cy = fx, fy, cx + 0.5, cy + 0.5
        self._scene.set_pose(self._camera_node, T_world_tile @ _CV_TO_GL)
        W, H = self.size
        rect: Rect | None = (0, 0, W, H)
        body_drawn = True
        if self._primitive._in_context():  # else the first draw: every part, uploaded by pyrender
            parts, rect = self._parts_in_view(T_world_tile, intrinsics)
            self._blank = not parts or rect is None
            if self._blank and self._scene_drawer is None:  # nothing to draw: an empty tile, without OpenGL
                if zero_outside:
                    colour.fill(0)
                if depth is not None:
                    depth.fill(1.0)
                return None
            body_drawn = not self._blank
            if body_drawn:
                self._select(parts)
        from OpenGL import GL

        if body_drawn:
            self._renderer.render(self._scene, self._pyrender.RenderFlags.FLAT)
        if self._scene_drawer is not None:  # the scene around the body: the whole tile, read whole
            self._draw_scene(T_world_tile, intrinsics, body_drawn)
            rect, self._blank = (0, 0, W, H), False
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self._target)
        if depth is not None:
            GL.glReadPixels(0, 0, W, H, GL.GL_DEPTH_COMPONENT, GL.GL_FLOAT, depth.ctypes.data)
        if self._resolve is not None:
            self._resolve.run()  # binds its output for reading
            w, h = self.colour_size
            GL.glReadPixels(0, 0, w, h, self._pixel_format, GL.GL_UNSIGNED_BYTE, colour.ctypes.data)
            rect = (0, 0, w, h)
        else:
            rect = _read_rect(colour, rect, zero_outside, self._pixel_format)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self._target)  # read_depth reads the tile's depth
        return rect

    def read_depth(self, cols: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Window depth of the last drawn tile at pixels (cols, rows bottom-up)."""
        from OpenGL import GL

        out = np.ones(len(cols), dtype=np.float32)
        if self._blank:  # not drawn: nothing anywhere
            return out
        for i, (c, r) in enumerate(zip(cols, rows)):
            GL.glReadPixels(int(c), int(r), 1, 1, GL.GL_DEPTH_COMPONENT, GL.GL_FLOAT, out[i:].ctypes.data)
        return out

    def read_segments(self, cols: np.ndarray, rows: np.ndarray, radius: int) -> np.ndarray:
        """Body segments of the last drawn tile in the square windows of half-size ``radius``
        (px) around pixels (cols, rows bottom-up): [n, 2 radius + 1, 2 radius + 1] int16, rows
        bottom-up, window centre at [radius, radius]; -1 where nothing was drawn or the
        window leaves the tile. One small read per pixel."""
        from OpenGL import GL

        side = 2 * radius + 1
        out = np.zeros((len(cols), side, side), dtype=np.uint8)
        if not self._blank and len(cols):  # not drawn: nothing anywhere
            W, H = self.size
            GL.glReadBuffer(SEGMENT_ATTACHMENT)
            GL.glPixelStorei(GL.GL_PACK_ROW_LENGTH, side)
            for i, (c, r) in enumerate(zip(cols, rows)):
                x0, x1 = max(int(c) - radius, 0), min(int(c) + radius + 1, W)
                y0, y1 = max(int(r) - radius, 0), min(int(r) + radius + 1, H)
                if x0 < x1 and y0 < y1:
                    at = out[i, y0 - int(r) + radius, x0 - int(c) + radius :]
                    GL.glReadPixels(x0, y0, x1 - x0, y1 - y0, GL.GL_RED, GL.GL_UNSIGNED_BYTE, at.ctypes.data)
            GL.glPixelStorei(GL.GL_PACK_ROW_LENGTH, 0)
            GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT0)
        return out.astype(np.int16) - 1

    # ------------------------------------------------------------ depth encoding
    def linear_depth(self, window: np.ndarray) -> np.ndarray:
        """z-depth (m along the tile axis) of window depth values; 0 where nothing was drawn."""
        n, f = self.znear, self.zfar
        w = np.asarray(window, dtype=np.float64)
        z = 2.0 * n * f / (f + n - (2.0 * w - 1.0) * (f - n))
        return np.where(w < 1.0, z, 0.0).astype(np.float32)

    def close(self) -> None:
        """Free the OpenGL context."""
        if self._context is None:
            return
        self._context.make_current()
        for drawer in self._scene_drawers.values():
            drawer.delete()
        self._scene_drawers, self._scene_drawer = {}, None
        if self._resolve is not None:
            self._resolve.delete()
        self._target.delete()
        self._resolve = None
        self._renderer.delete()
        self._context.delete_context()
        self._context = None


def _read_rect(colour: np.ndarray, rect: Rect, zero_outside: bool, pixel_format=None) -> Rect:
    """Read the bound framebuffer's two-channel (``pixel_format`` GL_RG; or GL_RGB) colour inside ``rect`` (top-left origin) into
    ``colour`` [H, W, 2] (rows bottom-up), zeroing the rest if ``zero_outside``; returns
    the rectangle in ``colour``'s rows."""
    from OpenGL import GL

    H, W = colour.shape[:2]
    x0, top, x1, bottom = rect
    y0, y1 = H - bottom, H - top  # OpenGL rows
    if zero_outside:
        colour[:y0] = 0
        colour[y1:] = 0
        colour[y0:y1, :x0] = 0
        colour[y0:y1, x1:] = 0
    GL.glPixelStorei(GL.GL_PACK_ROW_LENGTH, W)
    fmt = GL.GL_RG if pixel_format is None else pixel_format
    GL.glReadPixels(x0, y0, x1 - x0, y1 - y0, fmt, GL.GL_UNSIGNED_BYTE, colour[y0, x0:].ctypes.data)
    GL.glPixelStorei(GL.GL_PACK_ROW_LENGTH, 0)
    return x0, y0, x1, y1


def is_software_renderer(name: str) -> bool:
    """Whether an OpenGL renderer (``GL_RENDERER``) rasterises on the CPU (Mesa's llvmpipe,
    softpipe or swrast)."""
    return any(k in name.lower() for k in ("llvmpipe", "softpipe", "swrast"))


def _open_context(platform: str, size: tuple[int, int]):
    """A current headless OpenGL context of pyrender's ``platform`` ("osmesa" or "egl"; on
    EGL the device is ``EGL_DEVICE_ID``, default 0, as pyrender's own renderer picks it)."""
    if platform == "osmesa":
        from pyrender.platforms.osmesa import OSMesaPlatform

        context = OSMesaPlatform(*size)
    elif platform == "egl":
        from pyrender.platforms import egl

        device = egl.get_device_by_index(int(os.environ.get("EGL_DEVICE_ID", "0")))
        context = egl.EGLPlatform(*size, device=device)
    else:
        raise RuntimeError(f"PYOPENGL_PLATFORM={platform!r}: headless rendering needs 'osmesa' or 'egl'")
    context.init_context()
    context.make_current()
    return context


def _renderer_drawing_into(framebuffer: int, size: tuple[int, int]):
    """A pyrender renderer whose forward pass draws into ``framebuffer`` (0: the context's
    own buffer) instead of always into framebuffer 0."""
    import pyrender
    from OpenGL import GL

    class _Renderer(pyrender.Renderer):
        def _configure_forward_pass_viewport(self, flags):
            super()._configure_forward_pass_viewport(flags)
            GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, framebuffer)

    return _Renderer(*size)
