"""``render_dataset``: plan, lock, resume, fan shards out to worker processes, write the index.

One writer: the output folder is locked for the run (:mod:`simxr_data.locking`);
a second run into it is refused at once, naming the holder's pid.

Resuming: the plan is re-made from the arguments; a folder holding a dataset
of another plan (other arguments) is refused. Finished shards are kept when
intact (the sha256 the index recorded, else every CRC) and listing the planned
sequences; everything else is rendered again; leftover temporary files of a
killed run are removed. The inputs the workers need (body model, background
photos, library clips, the rig's tile plans) are checked before dataset.json
(``"complete": false``) is written, and a run that fails before its first shard
removes it again (:mod:`simxr_data.shards.dataset_writer`). index.parquet and
dataset.json (``"complete": true``) are written last, atomically, and not
rewritten by a re-run that finds nothing to do. dataset.json's per-joint
in-frame and visible shares total the counts each sequence's row carries in
its shard's metadata, kept shards' included (:func:`~simxr_data.shards.index.joint_visibility`).

Workers: ``workers`` processes (:func:`simxr_data.pool.run_jobs`: spawned, one
OpenGL context and one thread each - torch, OpenCV and llvmpipe are told so in
the worker, OpenMP/OpenBLAS/MKL through the workers' environment, since
numpy's threads cost several times more than they save on the small products
here when the cores are busy) take shards one at a time; the parent shows a
progress bar (frames/s, ETA). A dead worker stops the run with one line, the
workers die with the parent, Ctrl-C stops them and removes the temporary
files. With one worker everything runs in this process.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
from tqdm import tqdm

from ..atomic import atomic_write_bytes
from ..body import load_body
from ..errors import InputError
from ..library import MotionLibrary, sha256_file
from ..locking import os_problem
from ..pool import report_progress, run_jobs
from ..randomize.background import read_luma
from ..ray_pool import check_ray, run_jobs_on_ray
from ..shards.dataset_writer import DatasetWriter, index_rows
from ..shards.index import INDEX_NAME, VISIBILITY_KEY, dataset_json, joint_visibility
from ..shards.writer import ShardInfo
from ..timing import StageTimer
from .dataset_plan import DatasetPlan, RenderConfig, ShardJob, make_plan
from .frame_renderer import rig_tile_plans
from .worker import Worker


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
def finished_shards(plan: DatasetPlan, folder: DatasetWriter) -> dict[int, ShardInfo]:
    """Shards kept on resume: finished, intact (the sha256 the index recorded, else their
    CRCs; see :func:`~simxr_data.shards.dataset_writer.kept_shard`) and listing exactly the
    planned sequences. A damaged shard is rendered again."""
    done = {}
    for shard in plan.shards:
        info = folder.kept(shard.file, [s.sequence_id for s in shard.sequences])
        if info is not None:
            done[shard.index] = info
    return done


def check_inputs(plan: DatasetPlan) -> None:
    """Read what the workers will need before anything is written: every background photo
    and texture decodes, every library clip exists and matches its checksum (InputError otherwise)."""
    for photo in plan.background_files:
        read_luma(photo)  # an InputError naming the file if it does not decode
    for texture in plan.texture_files:
        if cv2.imread(str(texture), cv2.IMREAD_REDUCED_GRAYSCALE_8) is None:
            raise InputError(texture, "cannot read this image (unsupported or corrupt)")
    if plan.config.motions == "builtin":
        return
    sums = {r["id"]: r["checksum"] for r in MotionLibrary(plan.config.motions).rows()}
    for seq in plan.sequences:
        path = Path(seq.clip_file)
        if not path.is_file():
            raise InputError(path, f"clip of {seq.sequence_id} is missing from the motion library")
        if sha256_file(path) != sums.get(seq.sequence_id):
            raise InputError(
                path, f"clip of {seq.sequence_id} does not match the library index (damaged?); re-import it"
            )


# ------------------------------------------------------------------ workers
_WORKER = None


def _init_worker(plan: DatasetPlan, tile_plans, body) -> None:
    global _WORKER
    _WORKER = Worker(plan, tile_plans, body)


def _run_shard(shard: ShardJob) -> tuple[ShardInfo, dict[str, float]]:
    before = dict(_WORKER.timer.seconds)
    info = _WORKER.render_shard(shard, report_progress)
    after = _WORKER.timer.seconds
    return info, {k: after[k] - before.get(k, 0.0) for k in after}


def _init_collecting_worker(plan: DatasetPlan, tile_plans, body) -> None:
    """A worker that writes its shards into a folder of its own machine (``--collect``)."""
    local = Path(tempfile.mkdtemp(prefix="simxr-shards-"))
    _init_worker(replace(plan, config=replace(plan.config, out=local)), tile_plans, body)


def _run_shard_collected(shard: ShardJob) -> tuple[ShardInfo, dict[str, float], bytes]:
    """:func:`_run_shard` into the worker's own folder, then the shard's bytes for the driver."""
    info, seconds = _run_shard(shard)
    path = _WORKER.out / shard.file
    data = path.read_bytes()
    path.unlink()
    return info, seconds, data


def _write_collected(out: Path, info: ShardInfo, data: bytes) -> None:
    if hashlib.sha256(data).hexdigest() != info.sha256:
        raise RuntimeError(f"{info.file} arrived damaged from its worker (sha256 differs); re-run to resume")
    atomic_write_bytes(out / info.file, data)


def _close_worker() -> None:
    global _WORKER
    if _WORKER is not None:
        _WORKER.close()
        _WORKER = None


def _render(plan, todo, tile_plans, body, bar, timer, workers) -> dict[int, ShardInfo]:
    """Render ``todo`` (in this process with one worker, else in a pool, see :mod:`simxr_data.pool`;
    on Ray actors with ``--ray``, see :mod:`simxr_data.ray_pool`)."""
    import torch

    threads = torch.get_num_threads()
    out = {}
    how = {"describe": lambda shard: f"rendering {shard.file}", "on_progress": bar.update}
    if plan.config.ray is None:
        jobs = run_jobs(_run_shard, todo, workers, _init_worker, (plan, tile_plans, body), **how)
    else:  # the same jobs as Ray actors: the shards' bytes do not depend on where they are made
        collect = plan.config.collect
        fn, setup = (_run_shard_collected, _init_collecting_worker) if collect else (_run_shard, _init_worker)
        jobs = run_jobs_on_ray(fn, todo, workers, plan.config.ray, setup, (plan, tile_plans, body), **how)
    try:
        with contextlib.closing(jobs):
            for shard, (info, seconds, *collected) in jobs:
                if collected:  # --collect: the shard's bytes came back; written here
                    _write_collected(Path(plan.config.out), info, collected[0])
                out[shard.index] = info
                timer.merge(seconds)
    finally:
        _close_worker()
        torch.set_num_threads(threads)
    return out


def _disk_error(exc: OSError, out: Path, plan: DatasetPlan) -> InputError | None:
    """A full, read-only or size-limited disk as one line saying how to resume (else None)."""
    if exc.errno not in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EACCES):
        return None
    written = sum((out / s.file).exists() for s in plan.shards)
    return InputError(
        out, f"{os_problem(exc)} (wrote {written} of {len(plan.shards)} shards; free space and re-run to resume)"
    )


def describe_plan(plan: DatasetPlan, kept: int, frames_todo: int) -> str:
    """One line saying what a run is about to do (printed before the progress bar)."""
    cfg, (w, h) = plan.config, plan.output_size
    kept_part = f"; {kept} finished shards kept, {frames_todo:,} frames to go" if kept else ""
    where = f" on Ray ({cfg.ray})" if cfg.ray else ""
    scenes = plan.scenes.describe() if plan.scenes is not None else ""
    return (
        f"rendering {len(plan.sequences)} sequences, {plan.frames:,} frames ({plan.rig.name}: "
        f"{len(plan.rig.cameras)} cameras, {w}x{h}) into {len(plan.shards)} shards in {cfg.out}, "
        f"{max(1, min(cfg.workers, len(plan.shards)))} worker(s){where}{kept_part}{scenes}"
    )


# ------------------------------------------------------------------ entry point
def render_dataset(cfg: RenderConfig) -> RenderReport:
    """Render (or finish rendering) the dataset ``cfg`` describes; see the module doc."""
    t0 = time.perf_counter()
    plan = make_plan(cfg)
    if cfg.collect and cfg.ray is None:
        raise InputError(None, "--collect sends shards from Ray workers: give --ray too")
    if cfg.ray is not None:
        check_ray(cfg.ray)
    with DatasetWriter(cfg.out, "simxr-data render", plan.config_hash) as folder:
        try:
            return _render_locked(plan, folder, t0)
        except OSError as exc:
            err = _disk_error(exc, folder.out, plan)
            if err is None:
                raise
            raise err from None


def _render_locked(plan: DatasetPlan, folder: DatasetWriter, t0: float) -> RenderReport:
    cfg, out = plan.config, folder.out
    done = finished_shards(plan, folder)
    todo = [s for s in plan.shards if s.index not in done]
    report = RenderReport(out, shards_kept=len(done))
    timer = StageTimer()
    if todo:
        check_inputs(plan)
        # made once here and sent to the workers (pickled, a few MB), which then need not import
        # and build the body model themselves
        body = load_body(cfg.body, None, cfg.body_model)
        tile_plans = rig_tile_plans(plan.rig, plan.render_size, plan.output_size)
        frames_todo = sum(s.frames for shard in todo for s in shard.sequences)
        if cfg.progress:
            print(describe_plan(plan, len(done), frames_todo), file=sys.stderr, flush=True)
        with (
            folder.writing(dataset_json(plan, complete=False)),
            tqdm(
                total=plan.frames,
                initial=plan.frames - frames_todo,
                unit="frame",
                desc="rendering",
                disable=not cfg.progress,
                smoothing=0.1,
            ) as bar,
        ):
            t_render = time.perf_counter()
            progress = _Progress(bar)
            workers = max(1, min(cfg.workers, len(todo)))
            done.update(_render(plan, todo, tile_plans, body, progress, timer, workers))
            report.seconds = time.perf_counter() - t_render
            report.steady_fps = progress.steady_fps(workers)
        report.shards_written, report.frames_rendered = len(todo), frames_todo
    rows = index_rows({i: done[i] for i in range(len(plan.shards))})
    shares = joint_visibility(rows)  # the counts stay in the shards' metadata, not in the index
    rows = [{k: v for k, v in r.items() if k != VISIBILITY_KEY} for r in rows]
    folder.finish(rows, dataset_json(plan, True, len(rows), plan.frames, len(plan.shards), shares))
    report.stage_seconds = timer.as_dict()
    if not report.seconds:
        report.seconds = time.perf_counter() - t0
    return report


__all__ = ["INDEX_NAME", "RenderReport", "render_dataset"]
