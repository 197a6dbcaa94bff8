"""Worker processes for the long-running commands: run jobs, never hang, never orphan.

:func:`run_jobs` runs ``fn(job)`` for each job, in this process (one worker)
or in ``workers`` spawned processes, and yields ``(job, result)`` as each
finishes. ``render``, ``adt-shards``, ``fit-smpl`` and the imitation table use
it. :class:`Actors` keeps long-lived workers that hold state (the simulator's
batched environments) and answers calls on them, with the same guarantees.

What it guarantees, and how:

* **a dead worker stops the run within seconds**: each worker has its own
  pipe; the parent waits on every pipe and every process sentinel at once,
  so a worker killed at any moment (starting, receiving its set-up,
  mid-job) raises :class:`WorkerDied` ("worker 2 died (signal 9) while
  rendering shard-00002; re-run the same command to resume"; the CLI prints
  it as one line and exits 1). Nothing large goes through a pipe another
  process could leave unread: the set-up (e.g. a pickled body model) is sent
  to each worker on its own pipe after all have started, and a send to a dead
  worker fails with a broken pipe instead of blocking;
* **workers die with the parent**: each worker asks the kernel for SIGKILL
  when its parent dies (``prctl(PR_SET_PDEATHSIG)``, Linux) and a watchdog
  thread also exits it once its parent is gone (elsewhere); the
  multiprocessing resource tracker then ends as its last client is gone;
* **Ctrl-C is the parent's**: workers ignore SIGINT; the parent's
  KeyboardInterrupt stops and reaps them, and the caller removes its
  temporary files (the CLI prints one line, exit 130); SIGTERM to the parent
  does the same (:mod:`simxr_data.signals`; exit 143), a worker ends at its
  own SIGTERM;
* **one thread per worker** unless asked otherwise: OMP/OpenBLAS/MKL through
  the environment of the started workers, torch and OpenCV in the worker,
  and ``threadpoolctl``'s limits where that package is installed.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from multiprocessing.connection import Connection, wait
from typing import Any

from threadpoolctl import threadpool_limits

THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
PR_SET_PDEATHSIG = 1
_STOP_GRACE_S = 3.0

_REPORT: Callable[[Any], None] | None = None  # in a worker: sends progress to the parent
_LIMITS: Any = None  # threadpoolctl limits, kept alive


class WorkerDied(RuntimeError):
    """A worker process ended without finishing its job (the run stops; re-running resumes)."""

    def __init__(self, worker: int, exitcode: int | None, doing: str, how: str | None = None):
        if how is None:
            how = f"signal {-exitcode}" if exitcode is not None and exitcode < 0 else f"exit code {exitcode}"
        self.worker, self.exitcode, self.doing, self.how = worker, exitcode, doing, how
        super().__init__(f"worker {worker} died ({how}) while {doing}; re-run the same command to resume")

    def __reduce__(self):
        return (type(self), (self.worker, self.exitcode, self.doing, self.how))


# ------------------------------------------------------------------ in a worker
def _die_with_parent(parent_pid: int) -> None:
    """SIGKILL this process when its parent dies (Linux), plus a watchdog thread."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            libc = ctypes.CDLL(None, use_errno=True)  # this process's libc (find_library would run ldconfig)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def cap_threads(threads: int = 1) -> None:
    """Limit the thread pools this process already has (torch, OpenCV, threadpoolctl's)."""
    global _LIMITS
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)
    if "cv2" in sys.modules:
        sys.modules["cv2"].setNumThreads(threads)
    _LIMITS = threadpool_limits(threads)


def worker_setup(threads: int = 1, parent_pid: int | None = None) -> None:
    """What every worker process does first: die with its parent, leave Ctrl-C to the
    parent, use ``threads`` threads per pool."""
    _die_with_parent(os.getppid() if parent_pid is None else parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a forked worker does not keep the CLI's handler
    for name in THREAD_ENV:
        os.environ.setdefault(name, str(threads))
    cap_threads(threads)


def report_progress(value: Any) -> None:
    """Send ``value`` to the parent's ``on_progress`` (in the parent's own process: call it)."""
    if _REPORT is not None:
        _REPORT(value)


def _send_error(conn: Connection, exc: BaseException) -> None:
    try:
        conn.send(("error", exc))
    except Exception:  # noqa: BLE001 - not picklable: send its text
        text = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        conn.send(("error", RuntimeError(text)))


def _serve(conn: Connection, parent_pid: int, threads: int) -> None:
    """A worker's main: set up, then run jobs until told to stop (None) or the pipe closes."""
    global _REPORT
    worker_setup(threads, parent_pid)
    try:
        fn, setup, setup_args = conn.recv()
        if setup is not None:
            setup(*setup_args)
        cap_threads(threads)
        _REPORT = lambda value: conn.send(("progress", value))
        conn.send(("ready", None))
        while True:
            job = conn.recv()
            if job is None:
                return
            try:
                result = fn(job)
            except Exception as exc:  # noqa: BLE001 - reported to the parent, which raises it
                _send_error(conn, exc)
                return
            conn.send(("done", result))
    except (EOFError, BrokenPipeError, KeyboardInterrupt):  # the parent is gone or stopping
        return
    except Exception as exc:  # noqa: BLE001 - set-up failed: reported to the parent
        with contextlib.suppress(Exception):
            _send_error(conn, exc)


# ------------------------------------------------------------------ in the parent
@contextlib.contextmanager
def _thread_env(threads: int) -> Iterator[None]:
    """The thread-count variables (unless set) while workers are started: they inherit them."""
    added = [k for k in THREAD_ENV if k not in os.environ]
    for k in added:
        os.environ[k] = str(threads)
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


class _Worker:
    """A started worker: process, pipe, the job it holds (or None)."""

    def __init__(self, number: int, process, conn: Connection):
        self.number, self.process, self.conn = number, process, conn
        self.job: Any = None
        self.busy = False
        self.stopping = False  # told to exit after its last job


def _in_process(fn, jobs, setup, setup_args, on_progress) -> Iterator[tuple[Any, Any]]:
    global _REPORT
    if setup is not None:
        setup(*setup_args)
    previous, _REPORT = _REPORT, on_progress
    try:
        for job in jobs:
            yield job, fn(job)
    finally:
        _REPORT = previous


def run_jobs(
    fn: Callable[[Any], Any],
    jobs: Iterable[Any],
    workers: int,
    setup: Callable[..., None] | None = None,
    setup_args: tuple = (),
    describe: Callable[[Any], str] = lambda job: f"running {job!r}",
    on_progress: Callable[[Any], None] | None = None,
    threads: int = 1,
) -> Iterator[tuple[Any, Any]]:
    """``(job, fn(job))`` for every job as it finishes (see the module doc).

    ``setup(*setup_args)`` runs once per worker before its first job (``fn``, ``setup``
    and the arguments must pickle: module-level functions); ``describe(job)`` says what a
    worker was doing when it died ("rendering shard-00002"); values passed to
    :func:`report_progress` in ``fn`` reach ``on_progress`` here. An exception raised by
    ``fn`` in a worker is raised here; a worker's death raises :class:`WorkerDied`. With
    ``workers`` <= 1 everything runs in this process.
    """
    jobs = list(jobs)
    on_progress = on_progress or (lambda value: None)
    if workers <= 1 or len(jobs) <= 1:
        yield from _in_process(fn, jobs, setup, setup_args, on_progress)
        return
    ctx = mp.get_context("spawn")  # torch's and OpenGL's state do not survive fork
    pool: list[_Worker] = []
    try:
        with _thread_env(threads):
            for n in range(1, min(workers, len(jobs)) + 1):
                parent_conn, child_conn = ctx.Pipe()
                proc = ctx.Process(
                    target=_serve, args=(child_conn, os.getpid(), threads), daemon=True, name=f"simxr-worker-{n}"
                )
                proc.start()
                child_conn.close()
                pool.append(_Worker(n, proc, parent_conn))
        for w in pool:
            _send(w, (fn, setup, setup_args), "starting")
        yield from _supervise(pool, deque(jobs), describe, on_progress)
    finally:
        _stop(pool)


def _send(w: _Worker, payload: Any, doing: str) -> None:
    try:
        w.conn.send(payload)
    except (BrokenPipeError, ConnectionResetError, EOFError):
        w.process.join(_STOP_GRACE_S)
        raise WorkerDied(w.number, w.process.exitcode, doing) from None


def _doing(w: _Worker, describe) -> str:
    return describe(w.job) if w.busy else "starting"


def _supervise(pool: list[_Worker], todo: deque, describe, on_progress) -> Iterator[tuple[Any, Any]]:
    """Hand out jobs and collect results until every job is done; raise on any failure."""
    by_conn = {w.conn: w for w in pool}
    by_sentinel = {w.process.sentinel: w for w in pool}
    live = list(pool)
    while todo or any(w.busy for w in live):
        ready = wait([w.conn for w in live] + [w.process.sentinel for w in live], timeout=1.0)
        for obj in ready:
            w = by_conn.get(obj) or by_sentinel[obj]
            if w not in live:
                continue
            while w.conn.poll():  # what it sent before exiting comes first
                try:
                    kind, value = w.conn.recv()
                except (EOFError, ConnectionResetError):
                    break
                if kind == "progress":
                    on_progress(value)
                elif kind == "error":
                    raise value
                elif kind == "done":
                    job, w.job, w.busy = w.job, None, False
                    yield job, value
                if kind in ("ready", "done") and todo:
                    w.job, w.busy = todo.popleft(), True
                    _send(w, w.job, describe(w.job))
                elif kind in ("ready", "done"):
                    _send(w, None, "stopping")
                    w.stopping = True
                    live.remove(w)
                    break
            if w in live and not w.process.is_alive():
                w.process.join()
                raise WorkerDied(w.number, w.process.exitcode, _doing(w, describe))


def _stop(pool: list[_Worker]) -> None:
    """Let the workers told to stop exit, stop the rest at once (SIGTERM, then SIGKILL after
    a grace period) and reap all."""
    for w in pool:
        if w.process.is_alive() and not w.stopping:
            w.process.terminate()
    deadline = time.monotonic() + _STOP_GRACE_S
    for w in pool:
        w.process.join(max(0.0, deadline - time.monotonic()))
        if w.process.is_alive():
            w.process.kill()
            w.process.join()
        w.conn.close()


# ------------------------------------------------------------------ long-lived workers
def _serve_actor(conn: Connection, parent_pid: int, threads: int, factory: Callable[..., Any], args: tuple) -> None:
    """An actor's main: build its object, then run ``(method, args)`` calls until told to stop."""
    worker_setup(threads, parent_pid)
    try:
        obj = factory(*args)
        cap_threads(threads)
        conn.send(("ready", None))
        while True:
            call = conn.recv()
            if call is None:
                return
            method, call_args = call
            try:
                conn.send(("done", getattr(obj, method)(*call_args)))
            except Exception as exc:  # noqa: BLE001 - raised in the parent
                _send_error(conn, exc)
    except (EOFError, BrokenPipeError, KeyboardInterrupt):
        return
    except Exception as exc:  # noqa: BLE001 - building the object failed: reported to the parent
        with contextlib.suppress(Exception):
            _send_error(conn, exc)


class Actors:
    """``len(args)`` worker processes, worker ``k`` holding ``factory(*args[k])``.

    :meth:`call` runs one method on every worker at once and returns the results in
    worker order. A worker that dies (killed, out of memory) raises
    :class:`WorkerDied` within a second instead of leaving the caller waiting; an
    exception in a method is raised in the caller; workers die with the parent and
    ignore Ctrl-C, as :func:`run_jobs`'s do. ``fork`` is used where the platform has it
    (workers start at once; the objects must not need torch's or OpenGL's state),
    ``spawn`` elsewhere. Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, factory: Callable[..., Any], args: list[tuple], threads: int = 1, name: str = "worker"):
        ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
        self.name = name
        self._pool: list[_Worker] = []
        try:
            with _thread_env(threads):
                for n, worker_args in enumerate(args, start=1):
                    parent_conn, child_conn = ctx.Pipe()
                    proc = ctx.Process(
                        target=_serve_actor,
                        daemon=True,
                        name=f"simxr-{name}-{n}",
                        args=(child_conn, os.getpid(), threads, factory, worker_args),
                    )
                    proc.start()
                    child_conn.close()  # so a dead worker's pipe reads as closed here
                    self._pool.append(_Worker(n, proc, parent_conn))
            for kind, value in [self._receive(w, "starting") for w in self._pool]:
                if kind == "error":
                    raise value
        except BaseException:
            _stop(self._pool)
            raise

    def __len__(self) -> int:
        return len(self._pool)

    def _receive(self, w: _Worker, doing: str) -> tuple[str, Any]:
        while True:
            ready = wait([w.conn, w.process.sentinel], timeout=1.0)
            if w.conn in ready or w.conn.poll():
                try:
                    kind, value = w.conn.recv()
                except (EOFError, ConnectionResetError):  # its end closed: it is exiting
                    w.process.join(_STOP_GRACE_S)
                    raise WorkerDied(w.number, w.process.exitcode, doing) from None
                return kind, value
            if ready and not w.process.is_alive():
                w.process.join()
                raise WorkerDied(w.number, w.process.exitcode, doing)

    def call(self, method: str, per_worker_args: list[tuple]) -> list[Any]:
        """``[obj_k.method(*per_worker_args[k]) for each worker k]``, run in parallel."""
        doing = f"running {self.name}.{method}"
        for w, args in zip(self._pool, per_worker_args):
            _send(w, (method, args), doing)
        replies = [self._receive(w, doing) for w in self._pool]  # all of them: the pipes stay in step
        for kind, value in replies:
            if kind == "error":
                raise value
        return [value for _, value in replies]

    def close(self) -> None:
        """Ask every worker to exit, then reap them (stopping any that do not)."""
        for w in self._pool:
            with contextlib.suppress(OSError):
                w.conn.send(None)
            w.stopping = True
        deadline = time.monotonic() + _STOP_GRACE_S
        for w in self._pool:
            w.process.join(max(0.0, deadline - time.monotonic()))
        _stop(self._pool)
        self._pool = []

    def __enter__(self) -> Actors:  # noqa: PYI034 - Python 3.10 has no typing.Self
        return self

    def __exit__(self, *exc) -> None:
        self.close()


__all__ = ["Actors", "WorkerDied", "cap_threads", "report_progress", "run_jobs", "worker_setup"]
