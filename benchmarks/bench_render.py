"""Rendering speed: frames/s of ``simxr-data render`` and where the time goes.

    python benchmarks/bench_render.py                  # quest2, the settings below
    python benchmarks/bench_render.py --frames 120 --workers 1 2

For each setting it renders a fresh dataset (built-in motions, per-frame
randomisation, exact fisheye) with ``render_dataset`` and reports

* steady frames/s: after every worker has finished its first frame (worker
  start-up - importing torch, loading Anny, an OpenGL context - excluded) and
  camera images/s (frames x cameras);
* the breakdown of worker time by stage (summed over workers): posing,
  shading, rasterising (pyrender/OpenGL: drawing tiles, reading pixels),
  remapping (tiles -> exact fisheye, shrinking, background), randomising
  (draws, materials, backgrounds, sensor model), labels, encoding (PNG),
  writing (messages, MCAP);
* the share of everything but rasterising.

The load average before each run is printed: other processes on the machine
take cores from the workers and lower the figures.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
from pathlib import Path

from simxr_data.render import RenderConfig, render_dataset
from simxr_data.render.timing import STAGES

SETTINGS = {
    # name: (render size, output size)
    "default 640x480 -> 160x120": ((640, 480), (160, 120)),
    "render 320x240 -> 160x120": ((320, 240), (160, 120)),
    "full 640x480 -> 640x480": ((640, 480), (640, 480)),
}


def run(name: str, render: tuple[int, int], output: tuple[int, int], workers: int, frames: int, rig: str) -> dict:
    per_seq = 30
    sequences = max(workers * 2, frames // per_seq)
    tmp = Path(tempfile.mkdtemp(prefix="bench_render_"))
    try:
        load = os.getloadavg()[0]
        report = render_dataset(RenderConfig(
            out=tmp / "ds", rig=rig, sequences=sequences, frames_per_sequence=per_seq, workers=workers,
            render_size=render, output_size=output, sequences_per_shard=1, progress=False,
        ))  # fmt: skip
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    st = report.stage_seconds
    busy = sum(st.values())
    cams = {"quest2": 4}.get(rig, 2)
    return {
        "setting": name, "workers": workers, "frames": report.frames_rendered, "load": load,
        "fps": report.steady_fps, "images_per_s": report.steady_fps * cams, "wall_fps": report.fps,
        "shares": {k: st.get(k, 0.0) / busy for k in STAGES},
        "ms_per_frame": {k: 1000 * st.get(k, 0.0) / max(report.frames_rendered, 1) for k in STAGES},
        "non_raster": 1 - st.get("rasterising", 0.0) / busy,
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rig", default="quest2")
    ap.add_argument("--frames", type=int, default=240, help="frames per run (30-frame sequences)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    args = ap.parse_args()
    rows = []
    for name in args.settings:
        for w in args.workers:
            r = run(name, *SETTINGS[name], w, args.frames, args.rig)
            rows.append(r)
            print(f"{name:28s} workers {w}: {r['fps']:6.2f} frames/s ({r['images_per_s']:6.1f} images/s), "
                  f"non-raster {100 * r['non_raster']:4.1f} %  [load {r['load']:.1f}]", flush=True)  # fmt: skip
    print("\n| setting | workers | frames/s | images/s | non-raster | " + " | ".join(STAGES) + " |")
    print("|---|---:|---:|---:|---:|" + "---:|" * len(STAGES))
    for r in rows:
        stages = " | ".join(f"{r['ms_per_frame'][k]:.1f} ms ({100 * r['shares'][k]:.0f} %)" for k in STAGES)
        print(f"| {r['setting']} | {r['workers']} | {r['fps']:.2f} | {r['images_per_s']:.1f} | "
              f"{100 * r['non_raster']:.0f} % | {stages} |")  # fmt: skip
    print("\n(ms per frame are worker-seconds per frame, summed over workers; shares of worker time)")


if __name__ == "__main__":
    main()
