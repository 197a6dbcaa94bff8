"""One frame, end to end: scene -> tiles -> exact fisheye -> monochrome luminance + labels.

:class:`FrameRenderer` owns the backend and the per-camera lookup tables of a
rig at two sizes: the render size (what is rasterised and remapped, 640x480
by default) and the output size (what is stored, 160x120 by default).

The worn headset: ``T_world_headset = T_world_head @ T_head_headset``, the
Head joint's pose times the rig's mount, whose translation is re-anchored at
the body's own eyes (``mount + body.eyes_in_head - rig.EYES_IN_HEAD_M``), so a
rig written for the PHC mean-shape body sits on the eyes of any body. Every
camera follows: ``T_world_camera = T_world_headset @ T_headset_camera``. The
headset itself is not drawn, so it occludes nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..body.model import RiggedBody
from ..body.posing import PosedBody
from ..cameras.fov import image_rays
from ..rig import EYES_IN_HEAD_M, Rig
from ..scene.description import FrameScene
from ..skeleton import JOINT_INDEX, JOINT_NAMES
from ..timing import StageTimer
from .backend import PyrenderBackend
from .fisheye import (
    assemble,
    background_luma,
    body_luma,
    camera_range,
    composite,
    nearest_map,
    sample_background,
    shrink,
)
from .labels import (
    CameraLabels,
    JointProjection,
    adjacent_drawn,
    joint_labels,
    project_joints,
    segment_window_radius,
)
from .room import RoomCameras
from .shading import vertex_luma
from .tiles import MARGIN_PX, TilePlan, plan_cameras, shrunk_plan

HEAD = JOINT_INDEX["Head"]
#: mesh parts drawn (and frustum-culled) separately: joint segments grouped into 15 parts
PART_OF_JOINT = {"Head": 0, "Neck": 0, "Pelvis": 1, "Torso": 1, "Spine": 2, "Chest": 2, "L_Thorax": 2, "R_Thorax": 2}
for _k, _s in enumerate(("L", "R")):
    for _i, _names in enumerate((("Shoulder",), ("Elbow",), ("Wrist", "Hand"), ("Hip",), ("Knee",), ("Ankle", "Toe"))):
        PART_OF_JOINT.update({f"{_s}_{n}": 3 + 6 * _k + _i for n in _names})


def mesh_parts(body: RiggedBody) -> np.ndarray:
    """Part id [V] of every vertex (see :data:`PART_OF_JOINT`)."""
    lut = np.array([PART_OF_JOINT[n] for n in JOINT_NAMES])
    return lut[body.surface.group]


@dataclass(frozen=True, eq=False)
class CameraRender:
    """What one camera sees, at the output size, before the sensor: ``luma`` [h, w] float32
    (linear luminance, 1 = a white surface under unit light; body over the scene around
    it), ``mask`` [h, w] bool (the body covers at least half the pixel), ``range`` [h, w]
    float32 (m along the ray to the body, 0 = no body; None unless asked for), the
    camera's pose (4x4, OpenCV camera frame in the world) and its joint labels."""

    luma: np.ndarray
    mask: np.ndarray
    range: np.ndarray | None
    T_world_camera: np.ndarray
    labels: CameraLabels


def rig_tile_plans(rig: Rig, render_size: tuple[int, int], output_size: tuple[int, int]) -> list[TilePlan]:
    """Tile plans of every camera of ``rig`` at ``render_size`` (one shared tile size), with
    margins wide enough for the tiles to be shrunk to ``output_size`` (see :func:`shrunk_plan`)."""
    ratio = render_size[0] / output_size[0]
    multiple = int(ratio) if ratio == int(ratio) and render_size[1] % output_size[1] == 0 else 1
    return plan_cameras(
        [c.camera for c in rig.rescaled(tuple(render_size)).cameras],
        margin=MARGIN_PX + math.ceil(2 * max(ratio, 1.0)),
        multiple=multiple,
    )


def headset_mount(rig: Rig, body: RiggedBody) -> np.ndarray:
    """``T_head_headset`` for ``body``: the rig's mount moved to the body's eyes."""
    T = rig.T_head_headset.copy()
    T[:3, 3] += body.eyes_in_head - np.asarray(EYES_IN_HEAD_M)
    return T


def head_poses(posed: PosedBody) -> np.ndarray:
    """``T_world_head`` [T, 4, 4] of the Head joint."""
    T = np.broadcast_to(np.eye(4), (posed.num_frames, 4, 4)).copy()
    T[:, :3, :3] = posed.rotations[:, HEAD]
    T[:, :3, 3] = posed.joints[:, HEAD]
    return T


class FrameRenderer:
    """Renders frames of one rig (one OpenGL context; reuse it for every sequence).

    Args:
        rig: the headset (any size; rescaled here).
        body: a body of the model to be drawn (its topology and segments; every shape of
            a model shares them).
        render_size, output_size: (width, height) uniform scales of the rig's size.
        timer: where stage times go.
        plans: the tile plans of the rig at ``render_size`` (see :func:`rig_tile_plans`),
            computed here if not given (a few seconds).
        resolve_in_gl: where the tiles are shrunk to the output scale: in OpenGL (True),
            by OpenCV (False), or as the backend picks for the renderer (None; see
            :class:`~.backend.PyrenderBackend`).
        scene_meshes: whether scene meshes will be drawn (:meth:`set_scene`; the tiles then
            carry a third channel, the scene's coverage).
        room_block: the procedural room is ray cast once per ``room_block`` x ``room_block``
            output pixels (:class:`~.room.RoomCameras`): 1 every pixel, 2 a quarter of them.
    """

    def __init__(
        self,
        rig: Rig,
        body: RiggedBody,
        render_size: tuple[int, int],
        output_size: tuple[int, int],
        timer: StageTimer | None = None,
        plans: list[TilePlan] | None = None,
        resolve_in_gl: bool | None = None,
        scene_meshes: bool = False,
        room_block: int = 1,
    ):
        self.rig = rig
        channels = 3 if scene_meshes else 2
        self.rig_render = rig.rescaled(tuple(render_size))
        self.rig_out = rig.rescaled(tuple(output_size))
        self.timer = timer or StageTimer()
        self.plans: list[TilePlan] = plans or rig_tile_plans(rig, render_size, output_size)
        self.out_plans = [shrunk_plan(p, c.camera) for p, c in zip(self.plans, self.rig_out.cameras)]
        W, H = self.plans[0].size
        ws, hs = self.out_plans[0].size
        self.backend = PyrenderBackend(
            body.faces,
            body.num_vertices,
            (W, H),
            mesh_parts(body),
            body.surface.group,
            resolve=_resolve_factor((W, H), (ws, hs)),
            resolve_in_gl=resolve_in_gl,
            channels=channels,
        )
        self._segment_window = segment_window_radius(render_size[0] / output_size[0])  # (half-size, radius) px
        rows = max(len(p.tiles) for p in self.plans) * H
        self._atlas = np.zeros((rows // self.backend.resolve, W // self.backend.resolve, channels), dtype=np.uint8)
        self._z_atlas = np.ones((rows, W), dtype=np.float32)
        # whether tiles are shrunk here by their footprint rectangles alone (then the backend need
        # not zero the rest of them); the shrink factor if so, else 0
        align = self.backend.crop_align
        self._rect_shrink = align if align > 1 and (ws * align, hs * align) == self.backend.colour_size else 0
        self._small = np.zeros((max(len(p.tiles) for p in self.plans) * hs, ws, channels), dtype=np.uint8)
        self._near: list[np.ndarray | None] = [None] * len(self.plans)
        self.room_cameras = RoomCameras(self.rig_out, room_block)
        self._out_valid = [image_rays(c.camera)[1] for c in self.rig_out.cameras]

    @property
    def labels(self) -> tuple[str, ...]:
        return self.rig.labels

    def close(self) -> None:
        self.backend.close()

    def set_scene(self, scene_mesh) -> None:
        """The :class:`~simxr_data.scene_mesh.SceneMesh` drawn around the body from now on (None:
        none); frames name it in :attr:`~simxr_data.scene.description.FrameScene.mesh`."""
        self.backend.set_scene(scene_mesh)

    def camera_poses(self, T_world_headset: np.ndarray) -> dict[str, np.ndarray]:
        """Camera label -> ``T_world_camera`` [..., 4, 4] for headset poses [..., 4, 4]."""
        return {c.label: T_world_headset @ c.T_headset_camera for c in self.rig.cameras}

    def project_sequence(self, joints: np.ndarray, T_world_headset: np.ndarray) -> dict[str, JointProjection]:
        """Camera label -> the projection of joints [T, 24, 3] (world) of every frame of a
        sequence with headset poses [T, 4, 4]: one camera-model call per camera and
        sequence (pick frames with :meth:`JointProjection.frame`)."""
        poses = self.camera_poses(T_world_headset)
        return {
            rc.label: project_joints(joints, poses[rc.label], oc.camera, rc.camera)
            for rc, oc in zip(self.rig_render.cameras, self.rig_out.cameras)
        }

    def _joint_pixels(self, i: int, proj: JointProjection):
        """Tile, column and bottom-up row each joint's render pixel is fetched from."""
        plan = self.plans[i]
        W, H = plan.image_size
        c = np.rint(proj.uv_render[:, 0]).astype(int)
        r = np.rint(proj.uv_render[:, 1]).astype(int)
        ok = proj.in_frame & (c >= 0) & (c < W) & (r >= 0) & (r < H)
        c, r = np.clip(c, 0, W - 1), np.clip(r, 0, H - 1)
        ok &= plan.valid[r, c]
        mx, my = plan.map_x[r, c], plan.map_y[r, c]
        tile_h = plan.size[1]
        k = np.floor(my / tile_h).astype(int)
        return ok, k, np.rint(mx).astype(int), np.rint(my - k * tile_h).astype(int), plan.range_factor[r, c]

    def _shrunk_atlas(self, rects: list) -> np.ndarray:
        """The atlas of the tiles just drawn (``rects``: what :meth:`PyrenderBackend.render_into`
        returned for each) at the output plan's scale: shrunk here unless OpenGL resolved it."""
        hc = self.backend.colour_size[1]
        atlas = self._atlas[: len(rects) * hc]
        ws, hs = self.out_plans[0].size
        if (ws, hs) == self.backend.colour_size:
            return atlas
        for k, rect in enumerate(rects):
            _shrink_tile(atlas[k * hc : (k + 1) * hc], self._small[k * hs : (k + 1) * hs], rect, self._rect_shrink)
        return self._small[: len(rects) * hs]

    def _draw_tiles(
        self, i: int, T_world_camera: np.ndarray, joint_pixels: tuple, with_range: bool
    ) -> tuple[list, np.ndarray, np.ndarray]:
        """Draw camera ``i``'s tiles into the atlas (and the depth atlas if ``with_range``).
        Returns each tile's rectangle (:meth:`PyrenderBackend.render_into`), the window
        depth [24] at each joint's pixel (1 = nothing there; ``joint_pixels`` as
        :meth:`_joint_pixels` gives them) and the body segments around it [24, S, S]
        (:meth:`PyrenderBackend.read_segments`; -1 = nothing there)."""
        ok, kk, cols, rows = joint_pixels
        plan, H, hc = self.plans[i], self.plans[i].size[1], self.backend.colour_size[1]
        window = np.ones(len(ok), dtype=np.float32)
        half = self._segment_window[0]
        segments = np.full((len(ok), 2 * half + 1, 2 * half + 1), -1, dtype=np.int16)
        whole = not self._rect_shrink  # the rest of each tile is read too: zero it
        rects = []
        for k, t in enumerate(plan.tiles):
            z_view = self._z_atlas[k * H : (k + 1) * H] if with_range else None
            rects.append(
                self.backend.render_into(
                    _tile_pose(T_world_camera, t.R_camera_tile),
                    (t.fx, t.fy, t.cx, t.cy),
                    self._atlas[k * hc : (k + 1) * hc],
                    z_view,
                    whole,
                )
            )
            sel = ok & (kk == k)
            if sel.any():
                window[sel] = (
                    self.backend.read_depth(cols[sel], rows[sel]) if not with_range else z_view[rows[sel], cols[sel]]
                )
                segments[sel] = self.backend.read_segments(cols[sel], rows[sel], half)
        return rects, window, segments

    def _background(self, i: int, T_world_camera: np.ndarray, yaw: float, bg_luma: np.ndarray) -> np.ndarray:
        """The background camera ``i`` sees [h, w]: looked up along the rays of the room pass's
        pixel blocks (:class:`~.room.RoomCameras`) and upsampled: it lies at infinity and
        its cube map is no finer than the blocks."""
        rays = self.room_cameras.block_rays[i]
        world = (T_world_camera[:3, :3].astype(np.float32) @ rays.reshape(3, -1)).reshape(rays.shape)
        return self.room_cameras.upsample(i, sample_background(bg_luma, yaw, world))

    def _environment(
        self, i: int, T_world_camera: np.ndarray, scene: FrameScene, bg_luma: np.ndarray, room: list | None
    ) -> np.ndarray:
        """What camera ``i`` sees behind the body [h, w]: the room (premultiplied by where its
        rays meet it) over the background."""
        yaw = scene.background.yaw
        if room is None:
            return self._background(i, T_world_camera, yaw, bg_luma)
        lum, cover = room[i]
        if (cover[self._out_valid[i]] >= 0.999).all():
            return lum
        return lum + (1.0 - cover) * self._background(i, T_world_camera, yaw, bg_luma)

    def render(
        self,
        scene: FrameScene,
        joints: np.ndarray,
        body: RiggedBody,
        with_range: bool = False,
        projections: dict[str, JointProjection] | None = None,
    ) -> dict[str, CameraRender]:
        """All cameras of one frame: luminance, body masks, joint labels (and output-size
        range images if ``with_range``; else ``range`` is None); the sensor model is applied
        afterwards (:class:`~.camera_sensors.CameraSensors`). ``projections``: this frame's
        joint projections per camera if already made (see :meth:`project_sequence`)."""
        tm = self.timer
        with tm.stage("shading"):  # the body lit once for every tile of every camera
            surface = scene.surface
            luma = vertex_luma(
                scene.vertices,
                scene.normals,
                surface.albedo,
                surface.specular,
                scene.lights,
                scene.ambient,
                scene.eye,
                surface.shininess,
            )
            self.backend.set_body(scene.vertices, luma)
            if scene.mesh is not None:
                drawer = self.backend.scene_drawer
                if drawer is None or drawer.name != scene.mesh.name:
                    raise ValueError(f"frame names scene mesh {scene.mesh.name!r}; set_scene() it first")
                drawer.set_frame(scene.mesh.T_world_scene, scene.lights, scene.ambient, scene.eye, scene.mesh.tint)
        out: dict[str, CameraRender] = {}
        with tm.stage("remapping"):
            bg_luma = background_luma(scene.background)
        with tm.stage("room"):
            room = self.room_cameras.render(scene) if scene.room is not None else None
        for i, (rc, oc) in enumerate(zip(self.rig_render.cameras, self.rig_out.cameras)):
            T_wc = scene.T_world_cameras[rc.label]
            plan = self.plans[i]
            H = plan.size[1]
            with tm.stage("labels"):
                proj = (
                    projections[rc.label]
                    if projections is not None
                    else project_joints(joints, T_wc, oc.camera, rc.camera)
                )
                ok, kk, cols, rows, factor = self._joint_pixels(i, proj)
            with tm.stage("rasterising"):
                rects, window, segments = self._draw_tiles(i, T_wc, (ok, kk, cols, rows), with_range)
            with tm.stage("remapping"):
                size = oc.camera.size
                bg = self._environment(i, T_wc, scene, bg_luma, room)
                if all(rect is None for rect in rects):  # no body in view: the background alone
                    lum, mask = bg, np.zeros(size[::-1], bool)
                else:
                    lum_body, coverage, cover = body_luma(
                        shrink(assemble(self.out_plans[i], self._shrunk_atlas(rects)).la, size)
                    )
                    lum = composite(lum_body, cover, bg)
                    mask = (coverage >= 0.5) & self._out_valid[i]
                rng_out = None
                if with_range:
                    if self._near[i] is None:
                        self._near[i] = nearest_map(plan)
                    z = self.backend.linear_depth(self._z_atlas[: len(plan.tiles) * H])
                    rng_out = _shrink_range(camera_range(plan, self._near[i], z), size)
            with tm.stage("labels"):
                surface = self.backend.linear_depth(window) * np.where(ok, factor, 0.0)
                adjacent = ok & adjacent_drawn(segments, self._segment_window[1])
                labels = joint_labels(proj, surface, mask, body.joint_depth, adjacent)
            out[rc.label] = CameraRender(lum, mask, rng_out, T_wc, labels)
        return out


def _resolve_factor(tile: tuple[int, int], shrunk: tuple[int, int]) -> int:
    """The box-filter factor asked of the backend for tiles of size ``tile`` to reach
    ``shrunk``: their common integer ratio if it is a power of two, else 1. The backend
    applies it in OpenGL on GPUs; otherwise (:attr:`PyrenderBackend.resolve` 1, or another
    ratio) the tiles are shrunk here by OpenCV."""
    (W, H), (ws, hs) = tile, shrunk
    f = W // ws
    return f if f > 1 and not f & (f - 1) and (ws * f, hs * f) == (W, H) else 1


def _shrink_tile(tile: np.ndarray, small: np.ndarray, rect: tuple[int, int, int, int] | None, factor: int) -> None:
    """Area-average ``tile`` [H, W, 2] into ``small`` [h, w, 2]. ``tile`` holds the body only
    inside ``rect`` (x0, y0, x1, y1; None: nowhere). With ``factor`` (the sizes' integer
    ratio, the rectangle aligned to it) only the rectangle is read and shrunk, which gives
    the same average (a block lies either inside it or where the tile is 0); with 0 the
    whole tile is, and it must be 0 outside the rectangle."""
    if rect is None:
        small.fill(0)
    elif factor:
        x0, y0, x1, y1 = rect
        small.fill(0)
        small[y0 // factor : y1 // factor, x0 // factor : x1 // factor] = cv2.resize(
            tile[y0:y1, x0:x1], ((x1 - x0) // factor, (y1 - y0) // factor), interpolation=cv2.INTER_AREA
        )
    else:
        cv2.resize(tile, small.shape[1::-1], dst=small, interpolation=cv2.INTER_AREA)


def _tile_pose(T_world_camera: np.ndarray, R_camera_tile: np.ndarray) -> np.ndarray:
    T = T_world_camera.copy()
    T[:3, :3] = T_world_camera[:3, :3] @ R_camera_tile
    return T


def _shrink_range(rng: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Range at the output size: the nearest body surface within each output pixel (0 = none)."""
    h, w = rng.shape
    if (w, h) == tuple(size):
        return rng
    if w % size[0] or h % size[1]:
        return cv2.resize(rng, tuple(size), interpolation=cv2.INTER_NEAREST)
    sx, sy = w // size[0], h // size[1]
    r = np.where(rng > 0, rng, np.inf).reshape(size[1], sy, size[0], sx).min(axis=(1, 3))
    return np.where(np.isfinite(r), r, 0.0).astype(np.float32)
