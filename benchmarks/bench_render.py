"""Rendering speed: frames/s of ``simxr-data render`` and where the time goes.

    python benchmarks/bench_render.py                  # quest2, the settings below
    python benchmarks/bench_render.py --frames 120 --workers 1 2
    python benchmarks/bench_render.py --scenes room sphere --workers 1   # the room's cost
    python benchmarks/bench_render.py --scenes room mesh mesh-full --workers 1   # a 100 k-triangle --scene-mesh

For each setting it renders a fresh dataset (built-in motions, per-frame
randomisation, exact fisheye) with ``render_dataset`` and reports

* steady frames/s: after every worker has finished its first frame (worker
  start-up - importing torch, loading Anny, an OpenGL context - excluded) and
  camera images/s (frames x cameras);
* the breakdown of worker time by stage (summed over workers): posing,
  shading (lighting the body's vertices, writing the vertex buffer), rasterising
  (everything inside pyrender/OpenGL and the choice of what to draw: culling
  parts and finding each tile's footprint, drawing tiles, the supersampling
  resolve of the tiles where it runs in OpenGL - on GPUs, not on llvmpipe -
  reading pixels), remapping
  (shrinking the tiles' footprints on the CPU, tiles -> exact fisheye,
  background), randomising (draws,
  materials, backgrounds, sensor model), labels, encoding (PNG), writing
  (messages, MCAP), room (ray casting and shading the room, the body's
  shadow; ``--scene room``, the default);
* the share of everything but rasterising;
* with ``--resolve-cost``, what bringing the tiles to the output scale costs per
  default quest2 frame: drawn, box-filtered 4x in OpenGL and read back (how the
  renderer does it on a GPU), against drawn, read back at full size (inside
  the body's footprint, the rest zero-filled) and shrunk by OpenCV (how it
  does it on llvmpipe).

``--scenes mesh`` renders with ``--scene-mesh``, a scene generated here (a furnished room
with a doorway, ``--scene-triangles`` triangles, vertex colours, written as PLY), drawn at
render's level of detail (``--scene-max-triangles``, render's default); ``mesh-full`` draws
every triangle (``--scene-max-triangles 0``). With ``room`` in the same run the ratio of
their frames/s is printed.

The load average before each run is printed: other processes on the machine
take cores from the workers and lower the figures.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

from simxr_data.render import RenderConfig, render_dataset
from simxr_data.timing import STAGES

SETTINGS = {
    # name: (render size, output size)
    "default 640x480 -> 160x120": ((640, 480), (160, 120)),
    "render 320x240 -> 160x120": ((320, 240), (160, 120)),
    "full 640x480 -> 640x480": ((640, 480), (640, 480)),
}


def mesh_scene(path: Path, triangles: int) -> int:
    """Write a furnished room (7 x 6 x 2.7 m, a doorway, a table, shelves, a sofa, stools) of
    about ``triangles`` triangles (subdivided evenly) with random vertex colours to ``path``
    (PLY, z up); returns its triangle count."""
    import numpy as np
    import trimesh

    def box(size, centre):
        return trimesh.creation.box(size, trimesh.transformations.translation_matrix(centre))

    W, D, H, t = 7.0, 6.0, 2.7, 0.1
    parts = [box((W, D, t), (0, 0, -t / 2)), box((W, D, t), (0, 0, H + t / 2))]
    parts += [box((t, D, H), (x, 0, H / 2)) for x in (-W / 2, W / 2)] + [box((W, t, H), (0, D / 2, H / 2))]
    parts += [box(((W - 1) / 2, t, H), (s * (W + 1) / 4, -D / 2, H / 2)) for s in (-1, 1)]
    parts += [box((1, t, H - 2.1), (0, -D / 2, 2.1 + (H - 2.1) / 2))]  # over the doorway
    parts += [box((1.4, 0.8, 0.05), (2.0, 1.8, 0.75))]  # table
    parts += [box((0.05, 0.05, 0.73), (2.0 + dx, 1.8 + dy, 0.365)) for dx in (-0.65, 0.65) for dy in (-0.35, 0.35)]
    parts += [box((0.4, 1.8, 2.0), (-W / 2 + 0.25, 1.0, 1.0)), box((2.0, 0.9, 0.45), (-1.5, D / 2 - 0.5, 0.225))]
    for x, y in ((1.2, 1.2), (2.8, 1.2), (1.2, 2.4)):
        stool = trimesh.creation.cylinder(0.2, 0.45, sections=48)
        stool.apply_translation((x, y, 0.225))
        parts.append(stool)
    base = trimesh.util.concatenate(parts)
    edge = float(np.sqrt(9.0 * base.area / triangles))
    for _ in range(6):  # subdivision halves edges, so the count moves in steps: aim within 15 %
        mesh = base.subdivide_to_size(edge, max_iter=30)
        if abs(len(mesh.faces) / triangles - 1) < 0.15:
            break
        edge *= float(np.sqrt(len(mesh.faces) / triangles)) ** 0.5
    rng = np.random.default_rng(0)
    mesh.visual.vertex_colors = rng.uniform(40, 230, (len(mesh.vertices), 3)).astype(np.uint8)
    mesh.export(path)
    return len(mesh.faces)


def run(
    name: str,
    render: tuple[int, int],
    output: tuple[int, int],
    workers: int,
    frames: int,
    rig: str,
    scene: str,
    scene_mesh: Path | None = None,
    scene_max_triangles: int = RenderConfig.scene_max_triangles,
) -> dict:
    per_seq = 30
    sequences = max(workers * 2, frames // per_seq)
    tmp = Path(tempfile.mkdtemp(prefix="bench_render_"))
    try:
        load = os.getloadavg()[0]
        report = render_dataset(
            RenderConfig(
                out=tmp / "ds",
                rig=rig,
                sequences=sequences,
                frames_per_sequence=per_seq,
                workers=workers,
                render_size=render,
                output_size=output,
                sequences_per_shard=1,
                scene="room" if scene.startswith(("mesh", "room")) else scene,
                room_block=2 if scene == "room-block2" else 1,
                scene_mesh=scene_mesh if scene.startswith("mesh") else None,
                scene_max_triangles=0 if scene == "mesh-full" else scene_max_triangles,
                progress=False,
            )
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    st = report.stage_seconds
    busy = sum(st.values())
    cams = {"quest2": 4}.get(rig, 2)
    return {
        "setting": name,
        "scene": scene,
        "workers": workers,
        "frames": report.frames_rendered,
        "load": load,
        "fps": report.steady_fps,
        "images_per_s": report.steady_fps * cams,
        "wall_fps": report.fps,
        "shares": {k: st.get(k, 0.0) / busy for k in STAGES},
        "ms_per_frame": {k: 1000 * st.get(k, 0.0) / max(report.frames_rendered, 1) for k in STAGES},
        "non_raster": 1 - st.get("rasterising", 0.0) / busy,
    }


def resolve_cost(repeats: int = 60) -> dict[str, float]:
    """ms per default quest2 frame (8 tiles) of drawing a tile that sees the body and bringing
    it to the output scale: in OpenGL (resolve 4, what GPUs do), or read at full size
    ("full read") and shrunk by OpenCV ("opencv", what the renderer does on llvmpipe). The three are timed in turn, repeat by repeat (one OpenGL
    context each), so that they share whatever else runs on the machine; medians."""
    import cv2
    import numpy as np

    from simxr_data.body import load_body
    from simxr_data.render.backend import PyrenderBackend
    from simxr_data.render.frame_renderer import mesh_parts, rig_tile_plans
    from simxr_data.rig import load_rig

    cv2.setNumThreads(1)
    body = load_body("anny", None, None)
    plans = rig_tile_plans(load_rig("quest2"), (640, 480), (160, 120))
    tiles, t = sum(len(p.tiles) for p in plans), plans[0].tiles[0]
    W, H = plans[0].size
    pose = np.eye(4)
    pose[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]  # looking along +y at the standing body
    pose[:3, 3] = [0.0, -1.2, 0.3]
    v = body.bind_vertices.astype(np.float32)
    small = np.zeros((H // 4, W // 4, 2), np.uint8)
    runs = {}
    try:
        for name, in_gl in (("opengl", True), ("full read", False), ("opencv", False)):
            backend = PyrenderBackend(
                body.faces, body.num_vertices, (W, H), mesh_parts(body), resolve=4, resolve_in_gl=in_gl
            )
            backend.set_body(v, np.full(len(v), 0.5, np.float32))
            w, h = backend.colour_size
            runs[name] = (backend, np.zeros((h, w, 2), np.uint8), [])
        for k in range(repeats + 3):
            for name, (backend, la, times) in runs.items():
                t0 = time.perf_counter()
                backend.render_into(pose, (t.fx, t.fy, t.cx, t.cy), la)
                if name == "opencv":
                    cv2.resize(la, (W // 4, H // 4), dst=small, interpolation=cv2.INTER_AREA)
                if k >= 3:
                    times.append(time.perf_counter() - t0)
        out = {name: 1000 * float(np.median(times)) * tiles for name, (_, _, times) in runs.items()}
        out["coverage"] = float((runs["full read"][1][..., 1] > 0).mean())
    finally:
        for backend, _, _ in runs.values():
            backend.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rig", default="quest2")
    ap.add_argument("--frames", type=int, default=240, help="frames per run (30-frame sequences)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    ap.add_argument(
        "--scenes",
        nargs="+",
        default=["room"],
        choices=["room", "room-block2", "sphere", "mesh", "mesh-full"],
        help="--scene of each run (room-block2: the room with --room-block 2; mesh: --scene-mesh at the level "
        "of detail; mesh-full: every triangle)",
    )
    ap.add_argument("--scene-triangles", type=int, default=100_000, help="triangles of the mesh scene")
    ap.add_argument(
        "--scene-max-triangles",
        type=int,
        default=RenderConfig.scene_max_triangles,
        help="the mesh runs' level of detail (render's --scene-max-triangles)",
    )
    ap.add_argument("--resolve-cost", action="store_true", help="also time the OpenGL resolve (OSMesa)")
    args = ap.parse_args()
    if args.resolve_cost:
        c = resolve_cost()
        print(
            f"tiles drawn and brought to the output scale, per default frame: resolved in OpenGL "
            f"{c['opengl']:.1f} ms; read at full size {c['full read']:.1f} ms, + OpenCV shrink {c['opencv']:.1f} ms "
            f"[body on {100 * c['coverage']:.0f} % of the tile]"
        )
    scene_mesh = None
    if any(s.startswith("mesh") for s in args.scenes):
        scene_mesh = Path(tempfile.mkdtemp(prefix="bench_scene_")) / "room.ply"
        n = mesh_scene(scene_mesh, args.scene_triangles)
        print(f"mesh scene: {n:,} triangles ({scene_mesh})")
    rows = []
    for name in args.settings:
        for w in args.workers:
            for scene in args.scenes:
                r = run(name, *SETTINGS[name], w, args.frames, args.rig, scene, scene_mesh, args.scene_max_triangles)
                rows.append(r)
                print(
                    f"{name:28s} {scene:11s} workers {w}: {r['fps']:6.2f} frames/s ({r['images_per_s']:6.1f} images/s), "
                    f"non-raster {100 * r['non_raster']:4.1f} %  [load {r['load']:.1f}]",
                    flush=True,
                )
    print("\n| setting | scene | workers | frames/s | images/s | non-raster | " + " | ".join(STAGES) + " |")
    print("|---|---|---:|---:|---:|---:|" + "---:|" * len(STAGES))
    for r in rows:
        stages = " | ".join(f"{r['ms_per_frame'][k]:.1f} ms ({100 * r['shares'][k]:.0f} %)" for k in STAGES)
        print(
            f"| {r['setting']} | {r['scene']} | {r['workers']} | {r['fps']:.2f} | {r['images_per_s']:.1f} | "
            f"{100 * r['non_raster']:.0f} % | {stages} |"
        )
    print("\n(ms per frame are worker-seconds per frame, summed over workers; shares of worker time)")
    fps = {(r["setting"], r["workers"], r["scene"]): r["fps"] for r in rows}
    for (setting, w, scene), f in fps.items():
        room = fps.get((setting, w, "room"))
        if scene.startswith("mesh") and room:
            print(f"{setting}, {w} worker(s): {scene} scene {f:.2f} frames/s = {f / room:.2f}x the room's {room:.2f}")
    if scene_mesh is not None:
        shutil.rmtree(scene_mesh.parent, ignore_errors=True)


if __name__ == "__main__":
    main()
