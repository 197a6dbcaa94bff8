"""A scene mesh drawn with the body (render --scene-mesh): occlusion both ways, labels against a
direct ray cast, the whole command on a room with a doorway and a table."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import trimesh
from PIL import Image

from simxr_data import Dataset
from simxr_data.body import anny_body, pose_body
from simxr_data.builtin.generator import generate_clip
from simxr_data.randomize import DomainRandomizer, body_surface
from simxr_data.render import RenderConfig, frame_inputs, render_dataset
from simxr_data.render.frame_renderer import FrameRenderer, head_poses, headset_mount
from simxr_data.rig import load_rig
from simxr_data.scene_mesh import ScenePlacement, load_scene_mesh

T_FRAME = 12


def box(size, centre) -> trimesh.Trimesh:
    return trimesh.creation.box(size, trimesh.transformations.translation_matrix(centre))


def room_with(centre_xy, table_xy, table_top: float, albedo: int) -> trimesh.Trimesh:
    """A 5 x 5 x 2.6 m room (z up) around ``centre_xy``, a 1 m doorway in its -y wall, and an
    0.8 x 0.5 m table whose top (3 cm) is at ``table_top`` m, centred at ``table_xy``; the
    table's vertex colour is ``albedo`` (sRGB grey), the room's mid grey."""
    cx, cy = centre_xy
    room = [box((5, 5, 0.1), (cx, cy, -0.05)), box((5, 5, 0.1), (cx, cy, 2.65))]
    room += [box((0.1, 5, 2.6), (cx + x, cy, 1.3)) for x in (-2.5, 2.5)] + [box((5, 0.1, 2.6), (cx, cy + 2.5, 1.3))]
    room += [box((2.0, 0.1, 2.6), (cx + s * 1.5, cy - 2.5, 1.3)) for s in (-1, 1)]  # the doorway between them
    room += [box((1.0, 0.1, 0.5), (cx, cy - 2.5, 2.35))]  # the lintel over it
    room = trimesh.util.concatenate(room)
    room.visual.vertex_colors = np.tile([128, 128, 128, 255], (len(room.vertices), 1)).astype(np.uint8)
    tx, ty = table_xy
    table = [box((0.8, 0.5, 0.03), (tx, ty, table_top - 0.015))]
    table += [
        box((0.03, 0.03, table_top - 0.03), (tx + dx, ty + dy, (table_top - 0.03) / 2))
        for dx in (-0.38, 0.38)
        for dy in (-0.23, 0.23)
    ]
    table = trimesh.util.concatenate(table)
    table.visual.vertex_colors = np.tile([albedo, albedo, albedo, 255], (len(table.vertices), 1)).astype(np.uint8)
    return trimesh.util.concatenate([room, table])


@pytest.fixture(scope="module")
def walk():
    body = anny_body()
    rig = load_rig("quest2")
    posed = pose_body(body, generate_clip("walk", seed=0, duration=0.6, fps=30))
    return body, rig, posed, head_poses(posed) @ headset_mount(rig, body)


def _render(walk, scene=None, render_size=(160, 120), resolve_in_gl=None):
    """Frame T_FRAME of the walk (rendered at ``render_size``, stored at 160x120); with ``scene``
    (a SceneMesh in the motion's world) drawn around it, else the background alone. Returns
    the camera renders and the camera poses."""
    body, rig, posed, T_heads = walk
    fr = FrameRenderer(rig, body, render_size, (160, 120), resolve_in_gl=resolve_in_gl, scene_meshes=scene is not None)
    try:
        if scene is None:
            rz = DomainRandomizer(0, scene="sphere")
        else:
            origin = tuple(posed.joints[0, 0, :2])
            rz = DomainRandomizer(0, scene="mesh", placements={"walk": ScenePlacement(scene.name, origin, 0.0, origin)})
            fr.set_scene(scene)
        draw = rz.draw("walk", T_FRAME)
        cams = fr.camera_poses(T_heads[T_FRAME])
        inputs = frame_inputs.resolve_frame(
            posed, T_FRAME, body_surface(body, draw.outfit), draw, rz, T_heads[T_FRAME], cams, "walk"
        )
        return fr.render(inputs.scene, posed.joints[T_FRAME], body), cams
    finally:
        fr.close()


def _first_hit(origins: np.ndarray, targets: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """[N] where the segment from each origin to its target first crosses a triangle [F, 3, 3]
    (the fraction of the way, Moller-Trumbore, both sides; inf: nowhere), a few rays at a time."""
    out = np.full(len(origins), np.inf)
    v0, e1, e2 = triangles[:, 0], triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    for a in range(0, len(origins), 8):
        o, d = origins[a : a + 8], targets[a : a + 8] - origins[a : a + 8]
        p = np.cross(d[:, None], e2[None])  # [n, F, 3]
        det = np.einsum("nfk,fk->nf", p, e1)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = o[:, None] - v0[None]
        u = np.einsum("nfk,nfk->nf", s, p) * inv
        q = np.cross(s, e1[None])
        v = np.einsum("nk,nfk->nf", d, q) * inv
        t = np.einsum("fk,nfk->nf", e2, q) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6) & (t < 1 - 1e-6)
        out[a : a + 8] = np.where(hit, t, np.inf).min(axis=1)
    return out


@pytest.fixture(scope="module")
def scenes(walk, tmp_path_factory):
    """The walk's frame without a scene, and in the room with the table put between a camera and
    a visible joint, once with a white and once with a black table."""
    posed = walk[2]
    bare, cams = _render(walk)
    # the visible joint farthest below its camera: a table top fits between them
    label, j = max(
        ((c, j) for c in bare for j in np.flatnonzero(bare[c].labels.visible)),
        key=lambda cj: cams[cj[0]][2, 3] - posed.joints[T_FRAME, cj[1], 2],
    )
    cam, joint = cams[label][:3, 3], posed.joints[T_FRAME, j]
    top = (cam[2] + joint[2]) / 2
    at = cam + (joint - cam) * (cam[2] - top) / (cam[2] - joint[2])  # where the ray crosses the top's height
    folder = tmp_path_factory.mktemp("scene")
    out = {}
    for name, albedo in (("white.ply", 240), ("black.ply", 10)):
        room_with(posed.joints[0, 0, :2], at[:2], top, albedo).export(folder / name)
        out[name] = load_scene_mesh(folder / name)
        assert abs(out[name].floor) < 1e-6
    rendered = {name: _render(walk, scene)[0] for name, scene in out.items()}
    return bare, cams, (label, j), rendered, out["white.ply"]


def test_a_table_between_a_camera_and_the_body_shows_the_table(scenes):
    bare, _, (label, j), rendered, _ = scenes
    u, v = np.rint(bare[label].labels.uv[j]).astype(int)
    white, black = rendered["white.ply"][label], rendered["black.ply"][label]
    assert bare[label].mask[v, u] and bare[label].labels.visible[j]  # the body is there without the table
    assert not white.mask[v, u] and not black.mask[v, u]  # the table hides it
    assert white.luma[v, u] > black.luma[v, u] + 0.05  # and the pixel is the table's colour
    assert not white.labels.visible[j] and not white.labels.visible_depth[j]
    # the body hides the scene: where it is drawn whole, the table's colour changes nothing
    body = (bare[label].mask & white.mask & black.mask).astype(np.uint8)
    whole = cv2.erode(body, np.ones((3, 3), np.uint8)).astype(bool)  # off the outlines
    assert whole.sum() > 20
    diff = np.abs(white.luma - black.luma)[whole]
    assert diff.max() < 1e-6, (diff > 1e-6).sum()
    # the scene fills what was background before
    for c, r in rendered["white.ply"].items():
        assert (r.luma[~r.mask & (bare[c].luma > 0)] > 0).mean() > 0.99


def test_visibility_labels_agree_with_a_ray_cast_against_the_scene(scenes, walk):
    """A joint seen without the scene stays seen unless the scene's first crossing of the ray from
    the camera to it lies in front of the body's (both meshes ray-cast here); a joint not seen
    stays unseen."""
    bare, cams, _, rendered, scene = scenes
    body, posed = walk[0], walk[2]
    joints = posed.joints[T_FRAME]
    scene_triangles = scene.triangles()  # placed where it was drawn (the identity placement)
    body_triangles = posed.vertices[T_FRAME][body.faces].astype(np.float64)
    checked = occluded = 0
    for c, r in rendered["white.ply"].items():
        before = bare[c].labels
        origin = cams[c][:3, 3]
        seen = np.flatnonzero(before.in_frame)
        ray = joints[seen] - origin
        dist = np.linalg.norm(ray, axis=1, keepdims=True)
        side = np.cross(ray / dist, [0.0, 0.0, 1.0])
        side /= np.linalg.norm(side, axis=1, keepdims=True)
        up = np.cross(side, ray / dist)
        # the answer for rays to points ~2 output pixels around the joint too: robust pairs agree
        offsets = [np.zeros_like(side)] + [s * w * 0.04 for w in (side, up) for s in (-1, 1)]
        origins = np.repeat(origin[None], len(seen), 0)
        blocked = []
        for o in offsets:
            t_scene = _first_hit(origins, joints[seen] + o * dist, scene_triangles)
            t_body = np.full(len(seen), np.inf)
            near = np.isfinite(t_scene)  # only there does the body's first crossing matter
            t_body[near] = _first_hit(origins[near], joints[seen][near] + o[near] * dist[near], body_triangles)
            blocked.append(t_scene < t_body)
        blocked = np.stack(blocked)
        robust = (blocked == blocked[0]).all(axis=0)
        expected = before.visible[seen] & ~blocked[0]
        got = r.labels.visible[seen]
        bad = robust & (got != expected)
        assert not bad.any(), (c, seen[bad], got[bad], expected[bad])
        assert not (got & ~before.visible[seen]).any(), c  # the scene never makes a joint visible
        checked += int(robust.sum())
        occluded += int((robust & blocked[0] & before.visible[seen]).sum())
        assert np.array_equal(r.labels.in_frame, before.in_frame)
    assert checked >= 20 and occluded >= 1


def test_the_gpu_resolve_renders_the_scene_as_opencv_does(scenes, walk):
    """Supersampled tiles with the scene's third channel: box-filtered in OpenGL (as on GPUs)
    or by OpenCV (as on llvmpipe), the same images within 8-bit rounding, the same labels."""
    scene = scenes[4]
    gl, _ = _render(walk, scene, (320, 240), resolve_in_gl=True)
    cv, _ = _render(walk, scene, (320, 240), resolve_in_gl=False)
    for c in gl:
        diff = np.abs(gl[c].luma - cv[c].luma)
        assert diff.max() < 3 / 255 and diff.mean() < 0.3 / 255, c
        assert (gl[c].mask != cv[c].mask).mean() < 0.002, c
        assert np.array_equal(gl[c].labels.visible, cv[c].labels.visible), c


def test_render_in_a_room_with_a_doorway_and_a_table(tmp_path):
    """The command end to end: a trimesh-built GLB (y up, as glTF is; textured: a checker over the
    floor plan), placed, rendered, recorded."""
    mesh = room_with((0.0, 0.0), (1.4, 1.4), 0.75, 200)
    uv = (mesh.vertices[:, :2] + 2.5) / 5.0
    checker = ((np.indices((64, 64)).sum(axis=0) // 8 % 2) * 200 + 30).astype(np.uint8)
    image = Image.fromarray(np.stack([checker] * 3, axis=-1))
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, visual=trimesh.visual.TextureVisuals(uv=uv, image=image))
    mesh.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
    mesh.export(tmp_path / "room.glb")
    assert load_scene_mesh(tmp_path / "room.glb").parts[0].texture is not None
    out = tmp_path / "ds"
    cfg = RenderConfig(
        out=out,
        sequences=2,
        frames_per_sequence=3,
        render_size=(160, 120),
        scene_mesh=tmp_path / "room.glb",
        masks=True,
        progress=False,
    )
    report = render_dataset(cfg)
    assert report.frames_rendered == 6
    ds = Dataset(out)
    frame = ds.frame(ds.sequence_ids[0], 1)
    draw = frame.randomization["scene"]
    assert draw["kind"] == "mesh" and draw["mesh"][0]["file"] == "room.glb"
    for image in frame.images:
        assert (image > 0).mean() > 0.5  # the room is seen all round: walls, floor, table
    meta = json.loads((out / "dataset.json").read_text())
    assert meta["complete"]
