"""Scenes around the body: cube-map backgrounds, user panoramas and photos, rooms, shadows, textures."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from simxr_data.cli import main
from simxr_data.errors import InputError
from simxr_data.randomize.background import load_photo, procedural_background, read_luma
from simxr_data.randomize.room import WALL_CLEARANCE_M, lights_inside, resolve_room, sample_room
from simxr_data.randomize.sampler import DomainRandomizer
from simxr_data.randomness import rng_for
from simxr_data.render.camera_sensors import CameraSensors, radial_falloff
from simxr_data.render.fisheye import background_luma, sample_background
from simxr_data.render.room import CEILING, FLOOR, WALL_X, floor_shadow, intersect, shade_room
from simxr_data.render.textures import texture_albedo
from simxr_data.rig import load_rig
from simxr_data.scene.cubemap import cube_directions
from simxr_data.scene.description import Background, Block, Light, Room, Texture
from tests.simxr_data.render.lights_by_hand import light_at


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v, axis=0, keepdims=True)


def _sample(faces: np.ndarray, dirs: np.ndarray, yaw: float = 0.0) -> np.ndarray:
    """Background luma along directions [3, N]."""
    rays = np.ascontiguousarray(dirs.astype(np.float32)).reshape(3, 1, -1)
    return sample_background(background_luma(Background(faces)), yaw, rays).ravel()


def test_cube_map_lookups_are_seamless():
    """A smooth field put on the cube is read back along any direction, across face edges
    and corners, to the bilinear error alone; at face pixel centres exactly."""
    d = cube_directions(64)
    field = (0.5 + 0.2 * d[..., 0] + 0.15 * d[..., 1] + 0.1 * d[..., 2]).astype(np.float32)
    dirs = _unit(np.random.default_rng(0).normal(size=(3, 20000)))
    err = np.abs(_sample(field, dirs) - (0.5 + 0.2 * dirs[0] + 0.15 * dirs[1] + 0.1 * dirs[2]))
    assert err.max() < 2e-3
    centres = d[:, 1:-1, 1:-1].reshape(-1, 3).T
    assert np.abs(_sample(field, centres) - field[:, 1:-1, 1:-1].ravel()).max() < 1e-5
    # turned by a quarter (counter-clockwise seen from above), what was at -y is now at +x
    east = _sample(field, _unit([[1.0], [0.0], [0.0]]), yaw=math.pi / 2)
    assert east[0] == pytest.approx(0.5 - 0.15, abs=2e-3)


def _ring_roughness(faces: np.ndarray, centre: np.ndarray, radius: float = 0.01) -> float:
    """What is left of the picture on a small circle about ``centre`` after a constant and a
    gradient (the first harmonic) are taken out: a pinwheel is all higher harmonics."""
    ring = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    a = np.cross(centre, [1.0, 0.0, 0.0] if abs(centre[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(centre, a)
    dirs = _unit(centre[:, None] + radius * (np.outer(a, np.cos(ring)) + np.outer(b, np.sin(ring))))
    values = _sample(faces, dirs).astype(np.float64)
    basis = np.column_stack([np.ones_like(ring), np.cos(ring), np.sin(ring)])
    return float(np.abs(values - basis @ np.linalg.lstsq(basis, values, rcond=None)[0]).max())


def test_procedural_backgrounds_have_no_pole_artefacts():
    """The zenith and the nadir are points like any other: the picture about them is no
    rougher than about random points (an equirectangular image drawn in longitude and
    latitude pinches into a pinwheel there)."""
    points = _unit(np.random.default_rng(2).normal(size=(3, 40))).T
    for seed in range(6):
        faces = procedural_background(seed)
        elsewhere = np.percentile([_ring_roughness(faces, p) for p in points], 90)
        for pole in (np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])):
            assert _ring_roughness(faces, pole) <= 1.5 * elsewhere + 0.005, (seed, pole)
        assert faces.std() > 0.02


def test_panoramas_are_projected_by_longitude_and_latitude(tmp_path):
    """A 2:1 image and a .hdr are panoramas: the pixel at (longitude, latitude) is seen
    along that direction; an .exr too (through OpenEXR); HDR scaled to its 99th percentile."""
    H, W = 256, 512
    lat = (0.5 - (np.arange(H) + 0.5) / H) * np.pi
    img = np.repeat(((lat + np.pi / 2) / np.pi * 0.8 + 0.1)[:, None], W, axis=1).astype(np.float32)
    cv2.imwrite(str(tmp_path / "pano.png"), np.rint(np.dstack([img] * 3) * 255).astype(np.uint8))
    cv2.imwrite(str(tmp_path / "pano.hdr"), np.dstack([img * 5.0] * 3))
    import OpenEXR

    OpenEXR.File({"type": OpenEXR.scanlineimage}, {"RGB": np.dstack([img * 3.0] * 3)}).write(str(tmp_path / "p.exr"))
    dirs = _unit([[1.0, 0.3, -0.5, 0.0], [0.2, -1.0, 0.4, 0.1], [0.5, -0.2, 0.9, -1.0]])
    expected = (np.arcsin(dirs[2]) + np.pi / 2) / np.pi * 0.8 + 0.1
    png = _sample(load_photo(tmp_path / "pano.png"), dirs)
    assert np.abs(png - expected).max() < 0.012
    for name in ("pano.hdr", "p.exr"):
        hdr = _sample(load_photo(tmp_path / name), dirs)
        scale = float(np.percentile(img, 99))
        assert np.abs(hdr - np.clip(expected / scale, 0, 1)).max() < 0.02, name
    (tmp_path / "bad.hdr").write_bytes(b"#?RADIANCE\nnot really")
    with pytest.raises(InputError, match="bad.hdr"):
        read_luma(tmp_path / "bad.hdr")


def test_photos_are_pinhole_views_on_the_side_faces(tmp_path):
    """A photo that is not 2:1 is a 90 degree pinhole view: a dark dot at one of its
    pixels is seen along that pixel's ray (looking along +x, +y on the left, z up)."""
    W, H = 200, 120
    photo = np.full((H, W), 200, np.uint8)
    col, row = 150, 30
    cv2.circle(photo, (col, row), 3, 0, -1)
    cv2.imwrite(str(tmp_path / "photo.png"), photo)
    faces = load_photo(tmp_path / "photo.png")
    h = 1.0 - 2.0 * (col + 0.5) / W  # the horizontal coordinate (left +)
    z = (H / 2 - (row + 0.5)) * 2.0 / W
    ray = _unit([[1.0], [h], [z]])
    assert _sample(faces, ray)[0] < 0.35
    assert _sample(faces, _unit([[1.0], [-h], [z]]))[0] > 0.7  # not mirrored on this face
    # every other side face is the mirror image, so neighbouring faces meet at their edges
    edge = _unit([[1.0, 1.0], [1.0 - 1e-4, 1.0 + 1e-4], [0.1, 0.1]])
    a, b = _sample(faces, edge)
    assert abs(a - b) < 0.02


def _room(**kw) -> Room:
    paint = Texture("paint", 0.5, 0.0, 1.0)
    base = {
        "centre": (0.0, 0.0),
        "yaw": 0.0,
        "extent": (2.0, 2.0, 2.0, 2.0),
        "height": 2.5,
        "walls": (True, True, True, True),
        "ceiling": True,
        "floor": paint,
        "wall": paint,
        "ceiling_texture": paint,
    }
    return Room(**{**base, **kw})


def test_rays_meet_the_nearest_room_surface():
    o = np.array([[0.0], [0.0], [1.6]], np.float32)
    rays = _unit([[0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0], [-1.0, 0.0, 1.0, 0.0]]).astype(np.float32)
    hits = intersect(_room(), o, rays)
    assert list(hits.surface[:3]) == [FLOOR, WALL_X, CEILING]
    assert hits.t[:3] == pytest.approx([1.6, 2.0, 0.9], abs=1e-5)
    table = Block((1.0, 0.0), 0.0, (0.4, 0.4, 2.0), Texture("planks", 0.4, 0.2, 0.1))
    hits = intersect(_room(blocks=(table,)), o, rays)
    assert hits.surface[1] == 4 and hits.t[1] == pytest.approx(0.8, abs=1e-5)  # the block's near face
    open_room = _room(walls=(False, True, True, True), ceiling=False)
    hits = intersect(open_room, o, rays)
    assert np.isinf(hits.t[1]) and np.isinf(hits.t[2])  # through the open side and the open top
    turned = intersect(_room(yaw=math.pi / 4, extent=(1.0, 3.0, 3.0, 3.0)), o, rays)
    assert turned.t[1] == pytest.approx(math.sqrt(2), abs=1e-4)  # the +x wall, turned by 45 degrees


def _irradiance_by_hand(point, normal, lights, ambient):
    """Luma irradiance at a point with a unit normal, as render/room_rays.py states it (float64)."""
    e = ambient
    for lt in lights:
        energy = float(np.dot([0.299, 0.587, 0.114], lt.colour)) * lt.intensity
        to_light, scale = light_at(lt, point)
        e += energy * scale * max(normal @ to_light, 0.0)
    return e


def test_room_rays_find_the_surface_frame_and_the_light_there():
    """The compiled ray cast (render/room_rays.py): texture coordinates, footprints and the
    irradiance at hits on the floor, a wall turned by 30 degrees, and a turned block's
    top and side, against the formulas worked by hand."""
    from simxr_data.render.room_rays import cast, pack_lights, pack_room

    yaw = math.radians(30)
    table = Block((0.8, -0.3), 0.4, (0.6, 0.4, 0.7), Texture("planks", 0.4, 0.2, 0.1))
    room = _room(yaw=yaw, extent=(2.0, 1.5, 2.5, 3.0), blocks=(table,))
    lights = (
        Light("directional", (1.0, 0.9, 0.8), 0.7, direction=tuple(_unit([[0.3], [0.2], [-1.0]]).ravel())),
        Light("point", (1.0, 1.0, 1.0), 1.5, position=(0.2, 0.4, 2.2)),
        Light("spot", (0.8, 1.0, 1.0), 3.0, direction=(0.0, 0.0, -1.0), position=(0.6, -0.2, 2.3), cone=(0.3, 0.9)),
    )
    eye = np.array([0.0, 0.0, 1.6])
    wall_normal = np.array([math.cos(yaw), math.sin(yaw), 0.0])  # the +x wall's normal, outward
    block_top = np.array([*table.centre, table.size[2]])
    side_point = np.array(table.centre) - 0.2 * np.array([math.cos(0.4), math.sin(0.4)])  # -x side, middle
    targets = np.stack(
        [
            [0.5, 0.7, 0.0],  # floor
            eye + 3.0 * wall_normal - 0.6 * np.array([0.0, 0.0, 1.0]),  # towards the +x wall, below the eye
            block_top + [0.05, -0.05, 0.0],
            [side_point[0], side_point[1], 0.35],
        ]
    )
    rays = _unit((targets - eye).T)
    origins = np.repeat(eye[:, None], 4, 1).astype(np.float32)
    angles = np.full(4, 0.01, np.float32)
    shell, blocks = pack_room(room)
    t, surface, u, v, footprint, light = cast(
        origins,
        rays.astype(np.float32),
        angles,
        shell,
        blocks,
        pack_lights(lights),
        np.float32(0.05),
        np.zeros((1, 1), np.float32),
        np.ones(3, np.float32),
        -1,
    )
    assert list(surface) == [FLOOR, WALL_X, 4, 4]
    points = eye[:, None] + rays * t
    assert np.abs(points[:, 0] - targets[0]).max() < 1e-5 and (u[0], v[0]) == pytest.approx((0.5, 0.7), abs=1e-5)
    # the wall point in the room's frame: x = extent 2.0, u = its y, v = its height
    q = points[:, 1]  # the room is centred on the origin
    rx, ry = q[0] * math.cos(yaw) + q[1] * math.sin(yaw), q[1] * math.cos(yaw) - q[0] * math.sin(yaw)
    assert rx == pytest.approx(2.0, abs=1e-5) and (u[1], v[1]) == pytest.approx((ry, q[2]), abs=1e-5)
    assert points[2, 2] == pytest.approx(0.7, abs=1e-5)  # the block's top; its u, v: block x, y
    lx, ly = (points[:2, 2] - table.centre) @ np.array(
        [[math.cos(0.4), -math.sin(0.4)], [math.sin(0.4), math.cos(0.4)]]
    )
    assert (u[2], v[2]) == pytest.approx((lx, ly), abs=1e-5)
    normals = [
        np.array([0.0, 0.0, 1.0]),
        -wall_normal,
        np.array([0.0, 0.0, 1.0]),
        -np.array([math.cos(0.4), math.sin(0.4), 0.0]),
    ]
    for k, n in enumerate(normals):
        assert light[k] == pytest.approx(_irradiance_by_hand(points[:, k], n, lights, 0.05), rel=1e-4), k
        facing = max(abs(n @ rays[:, k]), 0.05)
        assert footprint[k] == pytest.approx(t[k] * 0.01 / facing, rel=1e-4)


def test_rim_blocks_take_their_neighbours_largest_value():
    """RoomCameras fills the blocks just outside a camera's valid region by a precomputed
    gather (render/room.py _rim): what a 3x3 dilation gives there, zeros further out."""
    from simxr_data.render.room import _rim

    rng = np.random.default_rng(4)
    yy, xx = np.mgrid[:30, :40]
    valid = (xx - 19.5) ** 2 + (yy - 14.5) ** 2 * 1.6 < 21.0**2  # touches the image sides
    values = np.where(valid, rng.uniform(0.1, 1.0, valid.shape), 0.0).astype(np.float32)
    rim, around = _rim(valid)
    flat = np.append(values.ravel(), 0.0)
    flat[rim] = flat[around].max(axis=1)
    expected = np.where(valid, values, cv2.dilate(values, np.ones((3, 3), np.uint8)))
    assert len(rim) > 50 and np.array_equal(flat[:-1].reshape(valid.shape), expected)


def test_the_body_shadows_the_floor():
    """Under a light from above the floor beneath a body is darker than the floor beside it."""
    rng = np.random.default_rng(0)
    body = np.column_stack([rng.uniform(-0.2, 0.2, 4000), rng.uniform(-0.15, 0.15, 4000), rng.uniform(0.1, 1.7, 4000)])
    sun = Light("directional", (1.0, 1.0, 1.0), 1.0, (0.0, 0.0, -1.0))
    shadow = floor_shadow(body, (sun,), np.array([0.0, 0.0, 1.0]))
    assert shadow is not None and shadow.light == 0
    o = np.array([[0.0, 1.0], [0.0, 0.0], [1.6, 1.6]], np.float32)  # one camera over the body, one beside it
    rays = _unit([[0.0, 0.0], [0.0, 0.0], [-1.0, -1.0]]).astype(np.float32)
    luma, hit = shade_room(_room(), (sun,), 0.1, shadow, o, rays, np.full(2, 0.01, np.float32))
    assert hit.all() and luma[0] == pytest.approx(0.5 * 0.1, abs=0.01) and luma[1] == pytest.approx(0.55, abs=0.01)
    luma, _ = shade_room(_room(shadows=False), (sun,), 0.1, shadow, o, rays, np.full(2, 0.01, np.float32))
    assert luma[0] == pytest.approx(luma[1])
    assert floor_shadow(body, (Light("directional", (1, 1, 1), 1.0, (0.0, 0.0, 1.0)),), np.zeros(3)) is None


def test_textures_vary_and_fade_with_distance():
    rng = np.random.default_rng(1)
    u, v = rng.uniform(-3, 3, 5000).astype(np.float32), rng.uniform(-3, 3, 5000).astype(np.float32)
    image = (np.indices((32, 32)).sum(0) % 2 * 1.0 + 0.5).astype(np.float32)
    for kind in ("planks", "tiles", "carpet", "concrete", "paint", "clutter", "image"):
        scale = 0.02 if kind == "carpet" else 0.3
        tex = Texture(kind, 0.5, 0.5, scale, 0.3, 7, image if kind == "image" else None)
        near = texture_albedo(tex, u, v, np.full(u.shape, 0.001, np.float32))
        assert near.dtype == np.float32 and 0.0 <= near.min() and near.max() <= 1.0
        assert near.std() > 0.01, kind
        if kind in ("carpet", "tiles", "clutter"):  # detail far below a pixel fades
            far = texture_albedo(tex, u, v, np.full(u.shape, 10.0, np.float32))
            assert far.std() < near.std(), kind
    with pytest.raises(ValueError, match="unknown texture kind"):
        Texture("marble", 0.5, 0.1, 1.0)


def test_clutter_is_flat_rectangles_with_sharp_edges_at_every_size():
    """Along a line the clutter pattern is piecewise flat (most steps zero) with jumps; its
    edges come at every size from one cell (1 m here) down to 1/16 of it."""
    tex = Texture("clutter", 0.5, 0.8, 1.0, 0.0, 11)
    u = np.linspace(0.0, 8.0, 40_000, dtype=np.float32)
    line = texture_albedo(tex, u, np.full(u.shape, 0.37, np.float32), np.full(u.shape, 1e-4, np.float32))
    steps = np.abs(np.diff(line))
    jumps = np.flatnonzero(steps > 0.02)
    assert (steps == 0).mean() > 0.98 and len(jumps) > 30
    runs = np.diff(jumps) * float(u[1] - u[0])  # m between edges
    assert runs.min() < 1 / 16 and runs.max() > 0.5
    assert line.min() < 0.3 and line.max() > 0.7  # tones spread around the albedo


def test_the_room_is_cast_per_pixel_or_per_block():
    """RoomCameras casts a ray per stored pixel by default, one per 2x2 block with scale 2."""
    from simxr_data.render.room import RoomCameras
    from simxr_data.rig import load_rig

    rig = load_rig("quest2").rescaled((160, 120))
    fine, coarse = RoomCameras(rig), RoomCameras(rig, 2)
    assert fine.block_rays[0].shape == (3, 120, 160) and coarse.block_rays[0].shape == (3, 60, 80)


def test_rooms_keep_clear_of_the_wearer_and_lights_stay_inside():
    draw = sample_room(rng_for(3, "room-test"))
    anchor = np.zeros(3)
    far = np.array([6.0, -5.0, 0.9])  # the wearer walked far from where the room was drawn
    room = resolve_room(draw, anchor, far)
    c, s = math.cos(room.yaw), math.sin(room.yaw)
    px, py = c * far[0] + s * far[1], c * far[1] - s * far[0]
    e = room.extent
    assert min(e[0] - px, e[1] + px, e[2] - py, e[3] + py) >= WALL_CLEARANCE_M - 1e-9
    for b in room.blocks:
        assert math.hypot(b.centre[0] - far[0], b.centre[1] - far[1]) > 0.7
    body = np.array([0.0, 0.0, 0.8])
    lamp = Light("point", (1.0, 1.0, 1.0), 16.0, (0.0, 0.0, -1.0), (9.0, 0.0, 2.0))
    sun = Light("directional", (1.0, 1.0, 1.0), 1.0, (0.0, 0.0, -1.0))
    moved, same = lights_inside((lamp, sun), _room(), body)
    assert same == sun and abs(moved.position[0]) <= 1.5 + 1e-9
    before = lamp.intensity / np.sum((np.array(lamp.position) - body) ** 2)
    after = moved.intensity / np.sum((np.array(moved.position) - body) ** 2)
    assert after == pytest.approx(before)  # the body gets the same light


def test_scene_choice_leaves_the_other_draws_alone():
    room, sphere = DomainRandomizer(4, scene="room").draw("s", 3), DomainRandomizer(4, scene="sphere").draw("s", 3)
    assert room.scene.kind == "room" and len(room.scene.room) == 1 and sphere.scene.room == ()
    a, b = room.to_dict(), sphere.to_dict()
    assert {k: v for k, v in a.items() if k != "scene"} == {k: v for k, v in b.items() if k != "scene"}


def test_aria_uses_its_measured_vignetting():
    rig = load_rig("aria")
    out = rig.rescaled(rig.render.output_size)
    sensors = CameraSensors(out)
    label = out.cameras[0].label
    measured, parametric = sensors.falloff[label], radial_falloff(out.cameras[0].camera)
    assert measured.max() == pytest.approx(1.0) and not np.allclose(measured, parametric, atol=0.05)
    quest = load_rig("quest2").rescaled((160, 120))
    q = CameraSensors(quest)
    assert np.array_equal(q.falloff["cam0"], radial_falloff(quest.camera("cam0").camera))


def test_render_scene_options_fail_clearly(tmp_path):
    runner = CliRunner()
    res = runner.invoke(main, ["render", "--out", str(tmp_path / "a"), "--textures", str(tmp_path / "none")])
    assert res.exit_code == 2 and "textures" in res.output and not (tmp_path / "a").exists()
    (tmp_path / "tex").mkdir()
    cv2.imwrite(str(tmp_path / "tex" / "wood.png"), np.full((8, 8), 90, np.uint8))
    res = runner.invoke(
        main, ["render", "--out", str(tmp_path / "b"), "--scene", "sphere", "--textures", str(tmp_path / "tex")]
    )
    assert res.exit_code == 2 and "--scene room" in res.output and not (tmp_path / "b").exists()
