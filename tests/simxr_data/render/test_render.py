"""Rendering: exact fisheye geometry, range along the ray, labels that agree with pixels."""

from __future__ import annotations

import ctypes.util
import fnmatch
import os
import subprocess
import sys

import cv2
import numpy as np
import pytest
import trimesh

from simxr_data import Dataset
from simxr_data.body import anny_body, pose_body
from simxr_data.builtin.generator import generate_clip
from simxr_data.cameras.fov import outline_rays, valid_pixels_and_rays
from simxr_data.randomize import DomainRandomizer, body_surface
from simxr_data.render.backend import PyrenderBackend
from simxr_data.render.camera_sensors import CameraSensors
from simxr_data.render.fisheye import assemble, camera_range, nearest_map
from simxr_data.render.frame_inputs import resolve_frame
from simxr_data.render.frame_renderer import FrameRenderer, head_poses, headset_mount
from simxr_data.render.shading import vertex_luma
from simxr_data.render.tiles import plan_cameras
from simxr_data.rig import EYES_IN_HEAD_M, invert, load_rig, shipped_rig_names
from simxr_data.scene.description import Light
from simxr_data.skeleton import JOINT_INDEX
from tests.simxr_data.render.lights_by_hand import light_at


@pytest.fixture(scope="module")
def body():
    return anny_body()


def _sphere_targets(camera, distance=0.5):
    """Points at ``distance`` along the rays of pixels spread over the whole valid region:
    the centre and rings at 30, 60 and 92 % of the way to the valid region's border."""
    c = np.array(camera.principal_point)
    border = np.asarray(camera.project(outline_rays(camera, count=10)))
    pix = np.concatenate([c[None]] + [c + f * (border - c) for f in (0.3, 0.6, 0.92)])
    rays, ok = valid_pixels_and_rays(camera, pix)
    return rays[ok] * distance


def _render_spheres(camera, centres, radius):
    """Alpha (coverage) and range images of small spheres at ``centres`` (camera frame)."""
    unit = trimesh.creation.icosphere(subdivisions=3)
    verts = np.concatenate([unit.vertices * radius + c for c in centres]).astype(np.float32)
    faces = np.concatenate([unit.faces + i * len(unit.vertices) for i in range(len(centres))])
    parts = np.repeat(np.arange(len(centres)), len(unit.vertices))
    plan = plan_cameras([camera])[0]
    backend = PyrenderBackend(faces, len(verts), plan.size, parts)
    try:
        backend.set_body(verts, np.ones(len(verts), np.float32))
        W, H = plan.size
        atlas = np.zeros((len(plan.tiles) * H, W, 2), np.uint8)
        z = np.ones((len(plan.tiles) * H, W), np.float32)
        for k, t in enumerate(plan.tiles):
            T = np.eye(4)
            T[:3, :3] = t.R_camera_tile  # the camera sits at the world origin
            backend.render_into(T, (t.fx, t.fy, t.cx, t.cy), atlas[k * H : (k + 1) * H], z[k * H : (k + 1) * H])
        alpha = assemble(plan, atlas).la[..., 1]
        rng = camera_range(plan, nearest_map(plan), backend.linear_depth(z))
    finally:
        backend.close()
    return alpha, rng, plan


@pytest.mark.parametrize("rig_name", shipped_rig_names())
def test_projection_truth_spheres_land_on_the_model_projection(rig_name):
    """Blob centroids of rendered spheres sit within 1 px of the camera model's projection of
    their centres, over the whole field of view, for every camera (640x480); the range image
    holds the distance along the ray (to the sphere's front), not the z-depth."""
    rig = load_rig(rig_name)
    for cam in rig.cameras:
        model = cam.camera
        centres = _sphere_targets(model)
        alpha, rng, plan = _render_spheres(model, centres, 0.01)
        expected = np.asarray(model.project(centres))
        n, labels, _, _ = cv2.connectedComponentsWithStats((alpha > 0).astype(np.uint8))
        assert n - 1 == len(centres), f"{rig_name}/{cam.label}: {n - 1} blobs for {len(centres)} spheres"
        ys, xs = np.mgrid[: alpha.shape[0], : alpha.shape[1]]
        w = alpha.astype(np.float64)
        for k in range(1, n):
            m = labels == k
            centroid = np.array([(xs[m] * w[m]).sum(), (ys[m] * w[m]).sum()]) / w[m].sum()
            i = int(np.argmin(np.linalg.norm(expected - centroid, axis=1)))
            err = np.linalg.norm(expected[i] - centroid)
            assert err < 1.0, f"{rig_name}/{cam.label}: sphere {i} off by {err:.2f} px"
            c = np.rint(expected[i]).astype(int)
            assert abs(rng[c[1], c[0]] - (0.5 - 0.01)) < 0.004  # range along the ray
        assert (alpha[~plan.valid] == 0).all()


def _tile_of_spheres(resolve: int, size=(252, 188)) -> np.ndarray:
    """One tile (luma, coverage; rows bottom-up) of colourful spheres drawn by a backend
    resolving by ``resolve`` in OpenGL."""
    unit = trimesh.creation.icosphere(subdivisions=3)
    centres = [(-0.1, -0.05, 0.5), (0.08, 0.02, 0.4), (0.0, 0.1, 0.7)]
    verts = np.concatenate([unit.vertices * 0.06 + c for c in centres]).astype(np.float32)
    faces = np.concatenate([unit.faces + i * len(unit.vertices) for i in range(len(centres))])
    luma = np.random.default_rng(0).uniform(size=len(verts)).astype(np.float32)
    backend = PyrenderBackend(faces, len(verts), size, resolve=resolve, resolve_in_gl=True)
    try:
        assert backend.colour_size == (size[0] // resolve, size[1] // resolve)
        backend.set_body(verts, luma)
        la = np.zeros((*backend.colour_size[::-1], 2), np.uint8)
        backend.render_into(np.eye(4), (200.0, 200.0, size[0] / 2 - 0.5, size[1] / 2 - 0.5), la)
    finally:
        backend.close()
    return la


def test_resolve_in_opengl_is_the_area_average():
    """Tiles box-filtered inside OpenGL (one draw, 4 bilinear taps per pixel) equal OpenCV's
    area average of the full tile within 8-bit rounding (63 px wide: two-channel rows of
    126 bytes, not a multiple of OpenGL's default 4-byte row alignment)."""
    full, resolved = _tile_of_spheres(1), _tile_of_spheres(4)
    assert resolved.shape == (47, 63, 2) and (full[..., 1] > 0).mean() > 0.1
    expected = cv2.resize(full, (63, 47), interpolation=cv2.INTER_AREA).astype(int)
    diff = np.abs(resolved.astype(int) - expected)
    assert diff.max() <= 2 and diff.mean() < 0.5


def test_resolve_runs_in_opengl_only_on_hardware_renderers():
    """On Mesa's CPU rasteriser (this machine) the backend reads full tiles and leaves the
    shrink to OpenCV (cheaper there); asked to, it resolves in OpenGL."""
    from simxr_data.render.backend import is_software_renderer

    assert is_software_renderer("llvmpipe (LLVM 15.0.6, 256 bits)") and is_software_renderer("softpipe")
    assert not is_software_renderer("NVIDIA H100 80GB HBM3/PCIe/SSE2")
    faces = np.array([[0, 1, 2]])
    for forced, factor in ((None, 1), (True, 4), (False, 1)):
        backend = PyrenderBackend(faces, 3, (64, 48), resolve=4, resolve_in_gl=forced)
        try:
            assert is_software_renderer(backend.renderer_name)
            assert backend.resolve == factor and backend.colour_size == (64 // factor, 48 // factor)
        finally:
            backend.close()


def _luma_by_hand(p, n, albedo, spec, lights, ambient, eye, shininess):
    """One vertex lit as render/shading.py states it, in float64, light by light."""
    diffuse, highlight = np.array(ambient, float), np.zeros(3)
    view = (eye - p) / np.linalg.norm(eye - p)
    for light in lights:
        energy = np.array(light.colour) * light.intensity
        to_light, scale = light_at(light, p)
        ndotl = max(n @ to_light, 0.0) * scale
        diffuse += ndotl * energy
        if ndotl > 0:
            h = (to_light + view) / np.linalg.norm(to_light + view)
            highlight += max(n @ h, 0.0) ** shininess * scale * energy
    colour = np.clip(albedo * diffuse + spec * highlight, 0, 1)
    return colour @ np.array([0.299, 0.587, 0.114])


def test_vertex_lighting_as_documented():
    """vertex_luma (Lambert + Blinn-Phong, directional, point and spot lights, clamped, luma)
    equals the formula of render/shading.py worked vertex by vertex."""
    rng = np.random.default_rng(3)
    p = rng.uniform(-1, 1, (200, 3))
    n = rng.normal(size=(200, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    albedo, spec = rng.uniform(0, 1, (200, 3)), rng.uniform(0, 0.3, 200)
    lights = (
        Light("directional", (1.0, 0.5, 0.25), 1.0, direction=(0.6, 0.0, -0.8)),
        Light("point", (1.0, 1.0, 1.0), 0.8, position=(0.3, 0.2, 1.5)),
        Light("spot", (0.9, 1.0, 0.8), 2.0, direction=(0.0, 0.0, -1.0), position=(0.0, 0.1, 2.0), cone=(0.3, 0.7)),
    )
    eye = np.array([0.0, -0.5, 1.6])
    got = vertex_luma(p, n, albedo, spec, lights, (0.1, 0.12, 0.1), eye, 12.0)
    want = [_luma_by_hand(*a, lights, (0.1, 0.12, 0.1), eye, 12.0) for a in zip(p, n, albedo, spec)]
    assert got.dtype == np.float32 and got.shape == (200,)
    assert np.abs(got - want).max() < 1e-5 and 0.02 < np.mean(got) < 0.98  # neither black nor saturated


def test_drawn_luma_is_the_vertices_luma():
    """A square facing the camera with a luma gradient across it: each pixel shows the luma
    interpolated between its vertices, the coverage 255."""
    verts = np.array([[-0.2, -0.2, 0.5], [0.2, -0.2, 0.5], [0.2, 0.2, 0.5], [-0.2, 0.2, 0.5]], np.float32)
    faces = np.array([[0, 2, 1], [0, 3, 2]])
    backend = PyrenderBackend(faces, 4, (96, 96))
    try:
        backend.set_body(verts, np.float32([0.2, 0.8, 0.8, 0.2]))  # dark left, bright right
        la = np.zeros((96, 96, 2), np.uint8)
        backend.render_into(np.eye(4), (100.0, 100.0, 47.5, 47.5), la)
    finally:
        backend.close()
    x = np.arange(96) - 47.5  # px from the centre; the square spans +-40 px
    expected = (0.5 + 0.3 * x / 40.0) * 255
    row = la[48, 10:86, 0].astype(float)
    assert np.abs(row - expected[10:86]).max() < 1.5
    assert (la[10:86, 10:86, 1] == 255).all() and (la[:6, :, 1] == 0).all() and (la[:, 90:, 1] == 0).all()


@pytest.mark.parametrize("rig_name", shipped_rig_names())
def test_tiles_cover_every_valid_pixel_at_full_density(rig_name):
    rig = load_rig(rig_name)
    for size in ((160, 120),):  # 640x480: the projection test renders through those plans
        plans = plan_cameras([c.camera for c in rig.rescaled(size).cameras])
        for plan in plans:
            W, H = plan.size
            v = plan.valid
            k = np.floor(plan.map_y / H)
            assert (plan.map_x[v] >= 0).all() and (plan.map_x[v] <= W - 1).all()
            assert (plan.map_y[v] - k[v] * H >= 0).all() and (plan.map_y[v] - k[v] * H <= H - 1).all()
            # neighbouring camera pixels (same tile) are at least one tile pixel apart
            same = v[:, 1:] & v[:, :-1] & (k[:, 1:] == k[:, :-1])
            step = np.hypot(np.diff(plan.map_x, axis=1), np.diff(plan.map_y, axis=1))[same]
            assert step.min() > 0.98


def render_frame(fr: FrameRenderer, body, posed, t: int, rz: DomainRandomizer, T_head, with_range=False):
    """Frame ``t`` of sequence "s" as the worker makes it: draw, resolve, render, expose."""
    draw = rz.draw("s", t)
    inputs = resolve_frame(posed, t, body_surface(body, draw.outfit), draw, rz, T_head, fr.camera_poses(T_head), "s")
    renders = fr.render(inputs.scene, posed.joints[t], body, with_range)
    return CameraSensors(fr.rig_out).expose(renders, inputs.sensor, inputs.noise_seeds)


@pytest.fixture(scope="module")
def frames(body):
    """A few rendered quest2 frames of a reaching motion (arms in view), with ranges."""
    rig = load_rig("quest2")
    posed = pose_body(body, generate_clip("reach", seed=2, duration=3.0))
    fr = FrameRenderer(rig, body, (320, 240), (160, 120))
    rz = DomainRandomizer(0)
    T_heads = head_poses(posed) @ headset_mount(rig, body)
    out = []
    plans = fr.plans
    try:
        for t in range(0, posed.num_frames, 6):
            out.append((t, render_frame(fr, body, posed, t, rz, T_heads[t], with_range=True)))
    finally:
        fr.close()
    return rig.rescaled((160, 120)), posed, T_heads, out, plans


def test_labels_agree_with_pixels(body, frames):
    rig, posed, _, rendered, _ = frames
    counts = {"visible": 0, "occluded": 0, "out": 0}
    grid = np.stack(np.meshgrid(np.arange(160.0), np.arange(120.0)), -1)
    valid_of = {cam.label: valid_pixels_and_rays(cam.camera, grid)[1] for cam in rig.cameras}
    for t, cams in rendered:
        for cam in rig.cameras:
            cf = cams[cam.label]
            lab = cf.labels
            valid = valid_of[cam.label]
            assert (cf.image[~valid] == 0).all()  # black outside the valid region
            uv = np.rint(lab.uv).astype(int)
            for j in range(24):
                if lab.visible[j]:
                    counts["visible"] += 1
                    assert lab.in_frame[j] and cf.mask[uv[j, 1], uv[j, 0]] == 255
                    surface = cf.range[uv[j, 1], uv[j, 0]]
                    assert surface < lab.range[j] + 0.05  # the seen surface is not far behind it
                elif lab.in_frame[j]:
                    counts["occluded"] += 1
                else:
                    counts["out"] += 1
                    p = (posed.joints[t, j] - cf.T_world_camera[:3, 3]) @ cf.T_world_camera[:3, :3]
                    ahead = np.arctan2(np.linalg.norm(p[:2]), p[2]) <= cam.camera.max_ray_angle
                    if ahead:  # a joint in front but out of frame projects outside the valid region
                        assert not bool(cam.camera.pixel_valid(lab.uv[j]))
    assert min(counts.values()) > 0, counts


def test_occluded_joints_are_behind_body_surfaces(body, frames):
    """An in-frame joint is occluded because another surface lies well in front of it."""
    _, _, _, rendered, _ = frames
    seen = 0
    for _, cams in rendered:
        for cf in cams.values():
            lab = cf.labels
            uv = np.rint(lab.uv).astype(int)
            for j in np.flatnonzero(lab.in_frame & ~lab.visible):
                if cf.mask[uv[j, 1], uv[j, 0]]:
                    seen += 1
                    surface = cf.range[uv[j, 1], uv[j, 0]]
                    assert surface < lab.range[j] - 0.5 * body.joint_depth[j]
    assert seen > 0


def test_headset_follows_the_head(body, frames):
    rig, _, _, rendered, _ = frames
    mount = headset_mount(load_rig("quest2"), body)
    assert np.allclose(
        mount[:3, 3] - load_rig("quest2").T_head_headset[:3, 3], body.eyes_in_head - np.asarray(EYES_IN_HEAD_M)
    )
    posed = frames[1]
    rel = []
    for t, cams in rendered:
        T_head = np.eye(4)
        T_head[:3, :3], T_head[:3, 3] = posed.rotations[t, JOINT_INDEX["Head"]], posed.joints[t, JOINT_INDEX["Head"]]
        rel.append(invert(T_head) @ cams["cam1"].T_world_camera)
    assert np.allclose(rel, rel[0], atol=1e-9)  # the camera is rigidly mounted on the head
    assert np.allclose(rel[0], mount @ rig.camera("cam1").T_headset_camera)


def test_same_frame_renders_identical_bytes(body, frames):
    _, posed, T_heads, rendered, plans = frames
    t, cams = rendered[1]
    fr = FrameRenderer(load_rig("quest2"), body, (320, 240), (160, 120), plans=plans)
    try:
        again = render_frame(fr, body, posed, t, DomainRandomizer(0), T_heads[t])
    finally:
        fr.close()
    for label, cf in cams.items():
        assert np.array_equal(cf.image, again[label].image)
        assert np.array_equal(cf.labels.visible, again[label].labels.visible)


def test_gpu_path_renders_what_the_cpu_path_does(body, frames):
    """With the supersampling resolve in OpenGL (what GPUs get: tiles shrunk before they
    are read, read whole, no footprints) the frames match the CPU path's (footprints,
    OpenCV's area average) to the 8-bit filtering of the resolve (1-2 grey levels on the
    body's edges, 0.01-0.04 on average), with the same labels."""
    _, posed, T_heads, rendered, plans = frames
    fr = FrameRenderer(load_rig("quest2"), body, (320, 240), (160, 120), plans=plans, resolve_in_gl=True)
    assert fr.backend.resolve == 2 and fr.backend.crop_align == 0
    rz = DomainRandomizer(0)
    try:
        for t, cams in rendered[:3]:
            gpu = render_frame(fr, body, posed, t, rz, T_heads[t])
            for label, cf in cams.items():
                diff = np.abs(cf.image.astype(int) - gpu[label].image.astype(int))
                assert diff.max() <= 4 and diff.mean() < 0.1, (t, label, diff.max(), diff.mean())
                assert (cf.mask != gpu[label].mask).mean() < 0.002
                assert np.array_equal(cf.labels.in_frame, gpu[label].labels.in_frame)
                assert (cf.labels.visible != gpu[label].labels.visible).sum() <= 1
    finally:
        fr.close()


def _render_in_subprocess(platform: str, out) -> None:
    """``simxr-data render`` of 3 default frames in a fresh process on ``platform``."""
    env = dict(os.environ, PYOPENGL_PLATFORM=platform)
    cmd = [
        sys.executable,
        "-c",
        "from simxr_data.cli import main; main()",
        "render",
        "--sequences",
        "1",
        "--frames-per-sequence",
        "3",
        "--workers",
        "1",
        "--out",
        str(out),
    ]
    subprocess.run(cmd, env=env, check=True, capture_output=True, timeout=300)


@pytest.mark.skipif(ctypes.util.find_library("EGL") is None, reason="no libEGL (Debian: libegl1 libegl-mesa0)")
def test_egl_renders_what_osmesa_renders(tmp_path):
    """The EGL path (a surfaceless context drawing into its own framebuffer, what GPU
    machines use) gives the OSMesa images; here both run on Mesa's CPU rasteriser, so
    they agree to 8-bit rounding and every label is identical."""
    for platform in ("egl", "osmesa"):
        _render_in_subprocess(platform, tmp_path / platform)
    egl, osmesa = (Dataset(tmp_path / p) for p in ("egl", "osmesa"))
    a, b = (d.sequence(d.sequence_ids[0]) for d in (egl, osmesa))
    diff = np.abs(a["images"].astype(int) - b["images"].astype(int))
    assert diff.max() <= 1 and (diff > 0).mean() < 1e-3
    assert (a["images"] > 0).mean() > 0.3  # a real picture, not two black ones
    for key in ("uv", "in_frame", "visible", "joints", "headset_pose"):
        np.testing.assert_array_equal(a[key], b[key])


@pytest.mark.parametrize(
    "nodes, expected", [((), "osmesa"), (("/dev/nvidia0",), "egl"), (("/dev/dri/renderD128",), "egl")]
)
def test_platform_is_egl_where_a_gpu_device_node_exists(monkeypatch, nodes, expected):
    """The automatic choice: EGL where an NVIDIA or DRM render node exists (and libEGL
    loads), OSMesa elsewhere; ``PYOPENGL_PLATFORM`` wins when set. The device nodes are
    faked (this machine has no GPU), the decision is the real function's."""
    from simxr_data.render import platform

    if expected == "egl" and ctypes.util.find_library("EGL") is None:
        pytest.skip("no libEGL")
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    monkeypatch.setattr(platform.glob, "glob", lambda pattern: fnmatch.filter(nodes, pattern))
    assert platform.configure_platform() == expected
    monkeypatch.setenv("PYOPENGL_PLATFORM", "osmesa")
    assert platform.configure_platform() == "osmesa"


def test_first_run_messages(tmp_path):
    """render says what it is about to do; Anny's one-time cache is detected (its build is announced)."""
    from anny.paths import get_anny_cache_path, set_anny_cache_path
    from click.testing import CliRunner

    from simxr_data.body.anny_body import anny_cache_ready
    from simxr_data.cli import main

    result = CliRunner().invoke(
        main,
        [
            "render",
            "--out",
            str(tmp_path / "ds"),
            "--sequences",
            "1",
            "--frames-per-sequence",
            "2",
            "--render-size",
            "160x120",
        ],
    )
    assert result.exit_code == 0, result.output
    assert (
        f"rendering 1 sequences, 2 frames (quest2: 4 cameras, 160x120) into 1 shards in {tmp_path / 'ds'}, 1 worker(s)"
    ) in result.stderr
    assert anny_cache_ready()  # built by the render above (or earlier)
    real = get_anny_cache_path()
    try:
        set_anny_cache_path(tmp_path / "empty")
        assert not anny_cache_ready()
    finally:
        set_anny_cache_path(real)
