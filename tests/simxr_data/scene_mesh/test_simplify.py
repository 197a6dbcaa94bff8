"""A scene's level of detail: cut to a budget, its shape and attributes kept, deterministic."""

from __future__ import annotations

import numpy as np
import trimesh

from simxr_data.render import RenderConfig
from simxr_data.render.dataset_plan import make_plan
from simxr_data.scene_mesh import load_scene_mesh
from simxr_data.scene_mesh.simplify import simplify_scene

from .test_scene_files import Y_UP, small_room, textured


def _fine_scene(tmp_path, textures: bool):
    """The small room subdivided to about 20 k triangles, with a sphere on the table (curved:
    what simplification has to approximate), as GLB (textured) or PLY (vertex colours)."""
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.2)
    sphere.apply_translation((1.0, 0.5, 0.96))
    mesh = trimesh.util.concatenate([small_room().subdivide_to_size(0.08, max_iter=20), sphere])
    if textures:
        mesh = textured(mesh)
        mesh.apply_transform(Y_UP)  # glTF is y-up
        path = tmp_path / "fine.glb"
    else:
        rng = np.random.default_rng(0)
        mesh.visual.vertex_colors = rng.integers(60, 200, (len(mesh.vertices), 3)).astype(np.uint8)
        path = tmp_path / "fine.ply"
    mesh.export(path)
    return load_scene_mesh(path)


def test_a_scene_is_cut_to_its_budget_keeping_its_shape_and_attributes(tmp_path):
    for textures in (False, True):
        scene = _fine_scene(tmp_path, textures)
        assert scene.num_faces > 15_000
        small = simplify_scene(scene, 4_000)
        assert 3_000 <= small.num_faces <= 4_000
        # the room's corners stay within 3 cm (an output pixel at 2 m); the textured file's
        # seams (unshared vertices) are open edges, which move a little
        assert np.allclose(small.bounds(), scene.bounds(), atol=0.03)
        assert (small.floor, small.name) == (scene.floor, scene.name)
        for before, after in zip(scene.parts, small.parts):
            assert after.faces.max() < len(after.vertices)
            assert np.allclose(np.linalg.norm(after.normals, axis=1), 1.0, atol=1e-4)
            lo, hi = before.colours.min(axis=0), before.colours.max(axis=0)
            assert (after.colours >= lo - 1e-6).all() and (after.colours <= hi + 1e-6).all()
            if textures:  # every texture coordinate is one the file had
                assert after.texture is before.texture
                old = {tuple(r) for r in before.uv.round(6)}
                assert all(tuple(r) in old for r in after.uv.round(6))
        # the sphere is still a sphere: its vertices about 0.2 m from its centre
        v = np.concatenate([p.vertices for p in small.parts]).astype(np.float64)
        near = np.linalg.norm(v - (1.0, 0.5, 0.96), axis=1)
        on_sphere = near[(near < 0.3) & (v[:, 2] > 0.8)]  # above the table top
        assert len(on_sphere) > 20 and np.abs(on_sphere - 0.2).max() < 0.03
        again = simplify_scene(scene, 4_000)
        assert all(np.array_equal(a.vertices, b.vertices) for a, b in zip(again.parts, small.parts))


def test_under_budget_or_no_limit_keeps_the_scene_and_the_budget_is_in_the_dataset_hash(tmp_path):
    scene = _fine_scene(tmp_path, textures=False)
    assert simplify_scene(scene, 0) is scene
    assert simplify_scene(scene, scene.num_faces) is scene

    def plan(budget):
        cfg = RenderConfig(
            out=tmp_path / "ds",
            sequences=1,
            frames_per_sequence=4,
            scene_mesh=tmp_path / "fine.ply",
            scene_max_triangles=budget,
            progress=False,
        )
        return make_plan(cfg)

    assert plan(40_000).config_hash != plan(5_000).config_hash
