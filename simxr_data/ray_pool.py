"""Jobs on a Ray cluster: :func:`run_jobs_on_ray`, the cluster form of :func:`simxr_data.pool.run_jobs`.

The same contract as the local pool: ``fn(job)`` for every job, ``(job, result)``
yielded as each finishes, ``setup(*setup_args)`` once per worker before its first
job, an exception raised by ``fn`` raised here, a lost worker (its node died, it
was killed) a :class:`~simxr_data.pool.WorkerDied` naming the job. Each worker is
a Ray actor holding one CPU; the set-up arguments (a body model, a plan) go
through Ray's object store once and are shared by every actor of a node.

``address``: ``"local"`` starts a Ray instance on this machine for the run (with
``workers`` CPUs) and stops it afterwards; ``"auto"`` joins the cluster this
machine belongs to (``ray start``); anything else is a cluster address
(``ray://host:10001`` or ``host:6379``). Every node needs the toolkit installed
and, for :func:`~simxr_data.render.render_dataset`, the output folder mounted at
the same path (the workers write the shards, the driver the index).

Ray is optional (``pip install 'simxr[ray]'``); without it, or without a
reachable cluster, :class:`~simxr_data.errors.InputError` says so in one line.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import socket
import threading
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from . import pool
from .errors import InputError
from .pool import WorkerDied

LOCAL = "local"


def check_ray(address: str) -> None:
    """What can be checked before a run starts: Ray is installed and, for a host:port
    address, something answers there (InputError otherwise)."""
    try:
        import ray  # noqa: F401
    except ImportError:
        raise InputError(None, "--ray needs the 'ray' package: pip install 'simxr[ray]'") from None
    if address not in (LOCAL, "auto"):
        _check_reachable(address)


def _connect(address: str, workers: int) -> bool:
    """Start or join Ray; True when this call started it (and must stop it)."""
    check_ray(address)
    import ray

    if ray.is_initialized():
        return False
    quiet = {"include_dashboard": False, "log_to_driver": False, "logging_level": logging.ERROR}
    os.environ.setdefault("RAY_ENABLE_UV_RUN_RUNTIME_ENV", "0")  # workers use this Python environment
    sigterm = signal.getsignal(signal.SIGTERM)
    try:
        if address == LOCAL:
            ray.init(num_cpus=workers, **quiet)
        else:
            ray.init(address=address, **quiet)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise InputError(None, f"cannot reach a Ray cluster at {address!r}: {exc}".splitlines()[0]) from None
    finally:  # ray.init sets its own SIGTERM handler (exit 15, silently): keep the CLI's (simxr_data.signals)
        if callable(sigterm) and threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, sigterm)
    return True


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """Refuse at once an address nothing answers at (Ray itself retries for minutes)."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise InputError(None, f"--ray {address!r}: give 'auto', or a cluster address as host:port or ray://host:port")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise InputError(None, f"cannot reach a Ray cluster at {address!r}: {exc.strerror or exc}") from None


class _Collector:
    """Progress values a job reports in an actor, handed back with its result."""

    def __init__(self) -> None:
        self.values: list[Any] = []

    def __call__(self, value: Any) -> None:
        self.values.append(value)


def _actor_class():
    import ray

    @ray.remote(num_cpus=1, max_restarts=0)
    class JobWorker:
        """One worker: set up once, then ``fn(job)`` per call."""

        def __init__(self, fn: Callable, setup: Callable | None, setup_args: tuple, threads: int):
            for name in pool.THREAD_ENV:
                os.environ[name] = str(threads)
            pool.cap_threads(threads)
            if setup is not None:
                setup(*setup_args)
            pool.cap_threads(threads)
            self.fn = fn

        def run(self, job: Any) -> tuple[Any, list[Any]]:
            collector = _Collector()
            previous, pool._REPORT = pool._REPORT, collector
            try:
                return self.fn(job), collector.values
            finally:
                pool._REPORT = previous

    return JobWorker


def run_jobs_on_ray(
    fn: Callable[[Any], Any],
    jobs: Iterable[Any],
    workers: int,
    address: str = LOCAL,
    setup: Callable[..., None] | None = None,
    setup_args: tuple = (),
    describe: Callable[[Any], str] = lambda job: f"running {job!r}",
    on_progress: Callable[[Any], None] | None = None,
    threads: int = 1,
) -> Iterator[tuple[Any, Any]]:
    """``(job, fn(job))`` for every job as it finishes, on ``workers`` Ray actors (module
    doc). Values passed to :func:`simxr_data.pool.report_progress` in ``fn`` reach
    ``on_progress`` when their job finishes."""
    jobs = list(jobs)
    on_progress = on_progress or (lambda value: None)
    if not jobs:
        return
    started = _connect(address, workers)
    import ray
    from ray.exceptions import RayActorError, RayTaskError

    actors: list = []
    try:
        shared = ray.put(setup_args)
        actor_class = _actor_class()
        actors = [actor_class.remote(fn, setup, shared, threads) for _ in range(min(workers, len(jobs)))]
        todo = deque(jobs)
        running: dict = {}  # object ref -> (worker number, job)
        for number, actor in enumerate(actors, start=1):
            if todo:
                job = todo.popleft()
                running[actor.run.remote(job)] = (number, job)
        while running:
            ready, _ = ray.wait(list(running), num_returns=1)
            ref = ready[0]
            number, job = running.pop(ref)
            try:
                result, reported = ray.get(ref)
            except RayTaskError as exc:
                cause = exc.as_instanceof_cause()
                raise (getattr(cause, "cause", None) or cause) from None
            except RayActorError:
                raise WorkerDied(number, None, describe(job), how="lost: its process or node died") from None
            for value in reported:
                on_progress(value)
            yield job, result
            if todo:
                nxt = todo.popleft()
                running[actors[number - 1].run.remote(nxt)] = (number, nxt)
    finally:
        for actor in actors:
            with contextlib.suppress(Exception):
                ray.kill(actor)
        if started:
            ray.shutdown()


def _holder_class():
    import ray

    @ray.remote(num_cpus=1, max_restarts=0)
    class ObjectHolder:
        """One long-lived object, its methods called remotely (:class:`RayActors`)."""

        def __init__(self, factory: Callable, args: tuple, threads: int):
            for name in pool.THREAD_ENV:
                os.environ[name] = str(threads)
            pool.cap_threads(threads)
            self.obj = factory(*args)
            pool.cap_threads(threads)

        def call(self, method: str, args: tuple) -> Any:
            return getattr(self.obj, method)(*args)

    return ObjectHolder


class RayActors:
    """:class:`simxr_data.pool.Actors` on Ray: worker ``k`` holds ``factory(*args[k])`` in a
    Ray actor of one CPU, :meth:`call` runs a method on all of them at once. An exception
    in a method is raised here; a lost actor raises :class:`~simxr_data.pool.WorkerDied`.
    ``address`` as :func:`run_jobs_on_ray`'s."""

    def __init__(
        self,
        factory: Callable[..., Any],
        args: list[tuple],
        address: str = LOCAL,
        threads: int = 1,
        name: str = "worker",
    ):
        self._started = _connect(address, len(args))
        self.name = name
        holder = _holder_class()
        self._actors = [holder.remote(factory, a, threads) for a in args]

    def __len__(self) -> int:
        return len(self._actors)

    def call(self, method: str, per_worker_args: list[tuple]) -> list[Any]:
        """``[obj_k.method(*per_worker_args[k]) for each worker k]``, run in parallel."""
        import ray
        from ray.exceptions import RayActorError, RayTaskError

        refs = [a.call.remote(method, args) for a, args in zip(self._actors, per_worker_args)]
        try:
            return ray.get(refs)
        except RayTaskError as exc:
            cause = exc.as_instanceof_cause()
            raise (getattr(cause, "cause", None) or cause) from None
        except RayActorError as exc:
            lost = next((k for k, r in enumerate(refs, start=1) if _failed(r)), 0)
            raise WorkerDied(lost, None, f"running {self.name}.{method}", how="lost: its process or node died") from exc

    def close(self) -> None:
        """Stop the actors (and Ray, where this object started it)."""
        import ray

        for actor in self._actors:
            with contextlib.suppress(Exception):
                ray.kill(actor)
        self._actors = []
        if self._started:
            ray.shutdown()
            self._started = False

    def __enter__(self) -> RayActors:  # noqa: PYI034 - Python 3.10 has no typing.Self
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _failed(ref) -> bool:
    import ray

    try:
        ray.get(ref, timeout=0)
    except Exception:  # noqa: BLE001 - any failure marks the lost actor
        return True
    return False


__all__ = ["LOCAL", "RayActors", "check_ray", "run_jobs_on_ray"]
