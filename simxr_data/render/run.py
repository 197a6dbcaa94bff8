"""``render_dataset``: plan, resume, fan shards out to worker processes, write the index.

Resuming: the plan is re-made from the arguments; a folder holding a dataset
of another plan (other arguments) is refused. Finished shards (final file
name, listing the planned sequences) are kept, everything else is rendered
again; leftover temporary files of a killed run are removed. index.parquet and
dataset.json (``"complete": true``) are written last, atomically.

Workers: ``workers`` processes (spawned, one OpenGL context and one thread
each: torch, OpenCV and llvmpipe are told so in the worker, OpenBLAS - numpy's
matrix products, whose threads cost several times more than they save on the
small products here when the cores are busy - through ``OPENBLAS_NUM_THREADS=1``
in the workers' environment unless set) take shards from a queue; the parent shows a progress bar (frames/s,
ETA). With one worker everything runs in this process.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import queue as queue_mod
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from ..shards.index import INDEX_NAME, dataset_json, prepare_dataset_folder, write_dataset_json, write_index
from ..shards.writer import ShardInfo, read_shard_info
from .pipeline import rig_tile_plans
from .plan import DatasetPlan, RenderConfig, ShardJob, make_plan
from .timing import StageTimer


@dataclass
class RenderReport:
    """What a run did: shards written and kept, frames rendered, wall time (s, from the start
    of rendering, workers' start-up included), steady frames/s (after every worker has
    finished its first frame) and seconds per stage summed over workers."""

    out: Path
    shards_written: int = 0
    shards_kept: int = 0
    frames_rendered: int = 0
    seconds: float = 0.0
    steady_fps: float = 0.0
    stage_seconds: dict[str, float] = field(default_factory=dict)

    @property
    def fps(self) -> float:
        return self.frames_rendered / self.seconds if self.seconds > 0 else 0.0


class _Progress:
    """The progress bar plus the time of every update (for the steady rate)."""

    def __init__(self, bar: tqdm):
        self.bar, self.times, self.done = bar, [], 0

    def update(self, n: int) -> None:
        self.bar.update(n)
        self.done += n
        self.times.append((time.perf_counter(), self.done))

    def steady_fps(self, workers: int) -> float:
        if len(self.times) <= workers:
            return 0.0
        (t0, n0), (t1, n1) = self.times[workers - 1], self.times[-1]
        return (n1 - n0) / (t1 - t0) if t1 > t0 else 0.0


# ------------------------------------------------------------------ output folder
def prepare_output(plan: DatasetPlan) -> Path:
    """Create or check the output folder; returns it. Refuses folders of other data or plans."""
    return prepare_dataset_folder(Path(plan.config.out), plan.config_hash, dataset_json(plan, complete=False))


def finished_shards(plan: DatasetPlan, out: Path) -> dict[int, ShardInfo]:
    """Shards already complete on disk (their metadata lists exactly the planned sequences)."""
    done = {}
    for shard in plan.shards:
        path = out / shard.file
        if not path.exists():
            continue
        try:
            info = read_shard_info(path)
        except Exception:  # unreadable: render again
            continue
        if [r["sequence"] for r in info.sequences] == [s.sequence_id for s in shard.sequences]:
            done[shard.index] = info
    return done


# ------------------------------------------------------------------ workers
_WORKER = None
_QUEUE = None


def _init_worker(plan: DatasetPlan, tile_plans, body, progress_queue) -> None:
    global _WORKER, _QUEUE
    from .worker import Worker

    _WORKER, _QUEUE = Worker(plan, tile_plans, body), progress_queue


def _run_shard(shard: ShardJob) -> tuple[ShardInfo, dict[str, float]]:
    before = dict(_WORKER.timer.seconds)
    info = _WORKER.render_shard(shard, lambda n: _QUEUE.put(n))
    after = _WORKER.timer.seconds
    return info, {k: after[k] - before.get(k, 0.0) for k in after}


def _render_in_process(plan, todo, tile_plans, body, bar, timer) -> dict[int, ShardInfo]:
    import torch

    from .worker import Worker

    threads = torch.get_num_threads()
    worker = Worker(plan, tile_plans, body)
    try:
        out = {}
        for shard in todo:
            out[shard.index] = worker.render_shard(shard, bar.update)
        timer.merge(worker.timer.seconds)
        return out
    finally:
        worker.close()
        torch.set_num_threads(threads)


@contextlib.contextmanager
def _single_threaded_blas():
    """``OPENBLAS_NUM_THREADS=1`` (unless set) while worker processes are started."""
    had = "OPENBLAS_NUM_THREADS" in os.environ
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        yield
    finally:
        if not had:
            del os.environ["OPENBLAS_NUM_THREADS"]


def _render_in_pool(plan, todo, tile_plans, body, bar, timer, workers) -> dict[int, ShardInfo]:
    ctx = mp.get_context("spawn")
    progress = ctx.Queue()
    out = {}
    with _single_threaded_blas(), ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                                                      initargs=(plan, tile_plans, body, progress)) as pool:  # fmt: skip
        pending = {pool.submit(_run_shard, s): s for s in todo}
        while pending:
            finished, _ = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
            _drain(progress, bar)
            for fut in finished:
                shard = pending.pop(fut)
                info, seconds = fut.result()
                out[shard.index] = info
                timer.merge(seconds)
        _drain(progress, bar)
    return out


def _drain(progress, bar) -> None:
    while True:
        try:
            bar.update(progress.get_nowait())
        except queue_mod.Empty:
            return


# ------------------------------------------------------------------ entry point
def render_dataset(cfg: RenderConfig) -> RenderReport:
    """Render (or finish rendering) the dataset ``cfg`` describes; see the module doc."""
    t0 = time.perf_counter()
    plan = make_plan(cfg)
    out = prepare_output(plan)
    done = finished_shards(plan, out)
    todo = [s for s in plan.shards if s.index not in done]
    report = RenderReport(out, shards_kept=len(done))
    timer = StageTimer()
    if todo:
        from ..body import load_body

        # made once here and sent to the workers (pickled, a few MB), which then need not import
        # and build the body model themselves
        body = load_body(cfg.body, None, cfg.body_model)
        tile_plans = rig_tile_plans(plan.rig, plan.render_size, plan.output_size)
        frames_todo = sum(s.frames for shard in todo for s in shard.sequences)
        with tqdm(total=plan.frames, initial=plan.frames - frames_todo, unit="frame", desc="rendering",
                  disable=not cfg.progress, smoothing=0.1) as bar:  # fmt: skip
            t_render = time.perf_counter()
            progress = _Progress(bar)
            workers = max(1, min(cfg.workers, len(todo)))
            if workers == 1:
                done.update(_render_in_process(plan, todo, tile_plans, body, progress, timer))
            else:
                done.update(_render_in_pool(plan, todo, tile_plans, body, progress, timer, workers))
            report.seconds = time.perf_counter() - t_render
            report.steady_fps = progress.steady_fps(workers)
        report.shards_written, report.frames_rendered = len(todo), frames_todo
    rows = []
    for shard in plan.shards:
        info = done[shard.index]
        rows += [{**r, "shard": info.file, "shard_sha256": info.sha256, "shard_messages": info.messages}
                 for r in info.sequences]  # fmt: skip
    write_index(out, rows)
    write_dataset_json(out, dataset_json(plan, True, len(rows), plan.frames, len(plan.shards)))
    report.stage_seconds = timer.as_dict()
    if not report.seconds:
        report.seconds = time.perf_counter() - t0
    return report


__all__ = ["INDEX_NAME", "RenderReport", "render_dataset"]
