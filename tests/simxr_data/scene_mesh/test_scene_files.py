"""Scene files: trimesh's formats into one geometry, the floor, bad files, the wearer's placement."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from PIL import Image

from simxr_data.cli import main
from simxr_data.errors import InputError
from simxr_data.scene_mesh import load_scene_mesh
from simxr_data.scene_mesh.placement import path_fits, scene_grid
from simxr_data.skeleton import JOINT_INDEX

Y_UP = trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0])  # z-up -> y-up (glTF's and OBJ's axes)


def box(size, centre) -> trimesh.Trimesh:
    return trimesh.creation.box(size, trimesh.transformations.translation_matrix(centre))


def small_room(floor_z: float = 0.0) -> trimesh.Trimesh:
    """A 4 x 3 x 2.5 m room (z up): floor slab, four walls, a table at (1, 0.5)."""
    parts = [box((4, 3, 0.1), (0, 0, floor_z - 0.05))]
    parts += [box((0.1, 3, 2.5), (x, 0, floor_z + 1.25)) for x in (-2, 2)]
    parts += [box((4, 0.1, 2.5), (0, y, floor_z + 1.25)) for y in (-1.5, 1.5)]
    parts += [box((1.0, 0.6, 0.04), (1.0, 0.5, floor_z + 0.74))]
    parts += [
        box((0.04, 0.04, 0.72), (1.0 + dx, 0.5 + dy, floor_z + 0.36)) for dx in (-0.45, 0.45) for dy in (-0.25, 0.25)
    ]
    return trimesh.util.concatenate(parts)


def textured(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """``mesh`` with planar texture coordinates and a small checker image."""
    uv = (mesh.vertices[:, :2] - mesh.vertices[:, :2].min(axis=0)) / np.ptp(mesh.vertices[:, :2], axis=0)
    checker = ((np.indices((8, 8)).sum(axis=0) % 2) * 180 + 40).astype(np.uint8)
    image = Image.fromarray(np.stack([checker, checker // 2, 255 - checker], axis=-1))
    return trimesh.Trimesh(
        mesh.vertices, mesh.faces, visual=trimesh.visual.TextureVisuals(uv=uv, image=image), process=False
    )


def _triangle_set(scene) -> np.ndarray:
    """Every triangle's corners in a fixed order, the triangles sorted: the geometry, whatever
    the order a format stores it in."""
    tri = np.array([sorted(map(tuple, t)) for t in np.round(scene.triangles(), 4)]).reshape(-1, 9)
    return tri[np.lexsort(tri.T[::-1])]


def test_obj_and_glb_written_by_trimesh_load_to_the_same_geometry(tmp_path):
    mesh = textured(small_room())
    mesh.apply_transform(Y_UP)  # both formats are y-up by convention
    mesh.export(tmp_path / "room.obj")
    mesh.export(tmp_path / "room.glb")
    obj, glb = load_scene_mesh(tmp_path / "room.obj"), load_scene_mesh(tmp_path / "room.glb")
    assert obj.num_faces == glb.num_faces == len(mesh.faces)
    assert np.allclose(_triangle_set(obj), _triangle_set(glb), atol=2e-4)
    assert np.allclose(obj.bounds(), [[-2.05, -1.55, -0.1], [2.05, 1.55, 2.5]], atol=1e-4)
    assert abs(obj.floor) < 1e-6 and abs(glb.floor) < 1e-6
    for scene in (obj, glb):  # the texture came along, turned linear
        (part,) = scene.parts
        assert part.uv is not None and part.texture is not None and part.texture.shape[2] == 3
    assert np.array_equal(obj.parts[0].texture, glb.parts[0].texture)


def test_ply_vertex_colours_units_up_and_floor(tmp_path):
    mesh = small_room(floor_z=0.3)
    mesh.apply_scale(100.0)  # centimetres
    mesh.visual.vertex_colors = np.tile([255, 128, 0, 255], (len(mesh.vertices), 1)).astype(np.uint8)
    mesh.export(tmp_path / "room.ply")
    with pytest.raises(InputError, match="absurd size"):  # read as metres: 400 m wide and 260 m tall
        load_scene_mesh(tmp_path / "room.ply")
    scene = load_scene_mesh(tmp_path / "room.ply", units="cm")
    assert scene.up == "z" and scene.scale == 0.01
    assert abs(scene.floor - 30.0) < 1e-3  # in the file's units, along its up axis
    assert np.allclose(scene.bounds()[:, 2], [-0.1, 2.5], atol=1e-4)  # the floor at z = 0
    assert np.allclose(scene.parts[0].colours[0], [1.0, 0.2158, 0.0], atol=2e-3)  # sRGB -> linear
    given = load_scene_mesh(tmp_path / "room.ply", units="cm", floor=30.0)
    assert np.allclose(given.bounds(), scene.bounds(), atol=1e-5)


def _bad_files(tmp_path) -> dict[str, tuple]:
    (tmp_path / "garbage.glb").write_bytes(b"glTF not really" * 10)
    (tmp_path / "points.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
    )
    wall = box((4, 0.1, 2.5), (0, 0, 1.25))
    wall = trimesh.Trimesh(wall.vertices, wall.faces[wall.face_normals[:, 2] < 0.5])  # no top: nothing faces up
    wall.export(tmp_path / "wall.ply")
    huge = small_room()
    huge.apply_scale(1000.0)  # millimetres read as metres
    huge.export(tmp_path / "huge.ply")
    return {
        "garbage.glb": ("cannot read this scene file",),
        "points.ply": ("no triangles",),
        "wall.ply": ("no floor found",),
        "huge.ply": ("absurd size", "--scene-units"),
        "missing.glb": ("no such scene file",),
    }


def test_each_bad_scene_file_is_one_line_exit_2_and_nothing_written(tmp_path):
    runner = CliRunner()
    for name, words in _bad_files(tmp_path).items():
        out = tmp_path / f"out_{name}"
        result = runner.invoke(main, ["render", "--scene-mesh", str(tmp_path / name), "--out", str(out), "--quiet"])
        assert result.exit_code == 2, (name, result.output)
        lines = [line for line in result.output.strip().splitlines() if line]
        assert len(lines) == 1 and name in lines[0], (name, result.output)
        assert all(w in lines[0] for w in words), (name, lines[0])
        assert not out.exists(), name


def _standing(x: float, y: float, frames: int = 4) -> np.ndarray:
    """Joints [T, 24, 3] of someone standing at (x, y): feet on the floor, head at 1.6 m."""
    j = np.zeros((frames, 24, 3))
    j[..., 0], j[..., 1], j[..., 2] = x, y, 0.9
    for name, z in (("L_Ankle", 0.08), ("R_Ankle", 0.08), ("L_Toe", 0.03), ("R_Toe", 0.03), ("Head", 1.6)):
        j[:, JOINT_INDEX[name], 2] = z
    j[:, JOINT_INDEX["L_Ankle"], 1] += 0.1
    return j


def test_a_path_through_the_table_or_a_wall_does_not_fit(tmp_path):
    small_room().export(tmp_path / "room.ply")
    scene = load_scene_mesh(tmp_path / "room.ply")
    grid = scene_grid(scene)
    T = np.eye(4)
    assert path_fits(grid, T, _standing(-0.8, -0.5))  # in the open
    assert not path_fits(grid, T, _standing(1.0, 0.5))  # inside the table
    assert not path_fits(grid, T, _standing(0.55, 0.25 - 0.1))  # the left foot at a table leg
    assert not path_fits(grid, T, _standing(2.0, 0.0))  # in a wall
    assert not path_fits(grid, T, _standing(5.0, 0.0))  # off the scene's floor
    walk = np.concatenate([_standing(x, -0.5, 1) for x in np.linspace(-1.5, 1.5, 12)])
    assert path_fits(grid, T, walk)
    assert not path_fits(grid, T, walk + [0, 1.0, 0])  # the same walk at y = 0.5 crosses the table


def test_an_exported_body_loads_back_with_its_vertices_and_bounds(tmp_path):
    from simxr_data import Dataset
    from simxr_data.body import anny_body
    from simxr_data.render import RenderConfig, render_dataset
    from simxr_data.scene_mesh.body_export import Z_UP_TO_Y_UP

    out = tmp_path / "ds"
    render_dataset(RenderConfig(out=out, sequences=1, frames_per_sequence=2, render_size=(160, 120), progress=False))
    seq = Dataset(out).sequence_ids[0]
    result = CliRunner().invoke(
        main, ["export-body", str(out), "--sequence", seq, "--frame", "1", "--out", str(tmp_path / "body.glb")]
    )
    assert result.exit_code == 0, result.output
    loaded = trimesh.load_scene(tmp_path / "body.glb")
    assert {"body", "headset", "camera_cam0", "camera_cam3"} <= set(loaded.graph.nodes_geometry)
    body_mesh = loaded.dump(concatenate=False)[[g for g in loaded.graph.nodes_geometry].index("body")]
    body = anny_body()
    assert len(body_mesh.vertices) == body.num_vertices and len(body_mesh.faces) == len(body.faces)
    frame = Dataset(out).frame(seq, 1)
    world = body_mesh.vertices @ Z_UP_TO_Y_UP[:3, :3]  # back to z up
    assert abs(world[:, 2].min()) < 0.05  # standing on the floor
    assert np.linalg.norm(world.mean(axis=0)[:2] - frame.joints[0, :2]) < 0.15  # around the pelvis
    top = world[:, 2].max()
    assert 1.65 < top < 1.80 and top > frame.joints[JOINT_INDEX["Head"], 2] + 0.15  # the default 1.75 m body
    bad = CliRunner().invoke(main, ["export-body", str(out), "--sequence", "nope", "--out", str(tmp_path / "x.glb")])
    assert bad.exit_code == 2 and "no sequence" in bad.output and not (tmp_path / "x.glb").exists()
