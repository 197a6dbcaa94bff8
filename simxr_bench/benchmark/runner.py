"""Run the steps of a benchmark plan, resumably: each finished step is kept.

``BENCH/benchmark.json`` records what the folder is (scale, rig, seed, motion
source) and, per finished step, its arguments and wall time. A re-run skips
the finished steps whose arguments are unchanged and runs the others; a step
that was interrupted is run again, and since every command of the toolkit
resumes itself (render keeps its finished shards, training its checkpoint),
little is redone. A folder made for another scale, rig, seed or motion source
is refused.

Up to ``jobs`` steps run at once, each in its own process with
``cores // jobs`` processes or threads (the steps' ``speed_args``), once every
step it comes ``after`` has finished. A step that the plan's order never lets
run beside another (every other step comes before or after it, as the render
and the report do) gets every core.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from simxr_data.atomic import atomic_write_bytes
from simxr_data.errors import InputError

from .plan import Step

STATE_FORMAT = "simxr-benchmark"
STATE_VERSION = 1
# how each program is started in a child process (the same Python as this one)
MODULES = {"simxr-data": "simxr_data", "simxr-bench": "simxr_bench"}


class StepFailed(RuntimeError):
    """A step's command exited non-zero; the message names the step, its log and its last line."""


@dataclass(frozen=True)
class Identity:
    """What a benchmark folder is; a re-run must agree on all of it."""

    scale: str
    rig: str
    seed: int
    motions: str | None

    def describe(self) -> str:
        src = f" --motions {self.motions}" if self.motions else ""
        return f"--scale {self.scale} --rig {self.rig} --seed {self.seed}{src}"


class BenchmarkState:
    """``benchmark.json`` (module doc): read, checked against ``identity``, updated per step."""

    def __init__(self, out: Path, identity: Identity):
        self.path = out / "benchmark.json"
        self.identity = identity
        self.steps: dict[str, dict] = {}
        if self.path.exists():
            try:
                data = json.loads(self.path.read_text())
                recorded = Identity(data["scale"], data["rig"], int(data["seed"]), data.get("motions"))
                self.steps = dict(data["steps"])
            except (OSError, ValueError, KeyError, TypeError) as exc:
                raise InputError(
                    self.path, f"is not a readable benchmark state ({exc}); remove it or use another --out"
                ) from None
            if data.get("format") != STATE_FORMAT or int(data.get("version", 0)) != STATE_VERSION:
                raise InputError(
                    self.path,
                    f"is {data.get('format')!r} version {data.get('version')}; this "
                    f"toolkit writes {STATE_FORMAT} version {STATE_VERSION}",
                )
            if recorded != identity:
                raise InputError(
                    out,
                    f"holds a benchmark run with {recorded.describe()}; re-run with those "
                    "options to resume it, or choose another --out",
                )

    def finished(self, step: Step) -> bool:
        done = self.steps.get(step.name)
        return done is not None and done.get("args") == list(step.args)

    def mark(self, step: Step, seconds: float) -> None:
        self.steps[step.name] = {"args": list(step.args), "seconds": round(seconds, 1)}
        self.save()

    def save(self) -> None:
        data = {"format": STATE_FORMAT, "version": STATE_VERSION, **self.identity.__dict__, "steps": self.steps}
        atomic_write_bytes(self.path, json.dumps(data, indent=1).encode())


def alone_steps(steps: list[Step]) -> set[str]:
    """Names of the steps that can never run beside another: every other step
    comes before them or after them in the plan's order (``after``, followed through)."""
    before: dict[str, set[str]] = {}
    for s in steps:  # a plan lists each step after the steps it needs
        before[s.name] = set(s.after).union(*(before.get(a, set()) for a in s.after))
    names = set(before)
    return {n for n in names if all(n in before[m] or m in before[n] for m in names - {n})}


def step_threads(steps: list[Step], jobs: int, cores: int | None = None) -> dict[str, int]:
    """Processes or threads per step: ``cores // jobs``, or every core for an
    :func:`alone_steps` step."""
    cores = cores or os.cpu_count() or 1
    shared = max(1, cores // max(1, jobs))
    alone = alone_steps(steps)
    return {s.name: cores if s.name in alone else shared for s in steps}


def write_commands(steps: list[Step], path: Path, threads: dict[str, int], device: str) -> None:
    """Every step's command as a shell script, in plan order (``threads`` per step name)."""
    lines = ["#!/usr/bin/env bash", "# The steps of this benchmark (simxr-bench run), in order.", "set -euo pipefail"]
    lines += [shlex.join(s.command(threads[s.name], device)) for s in steps]
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())


def _child(step: Step, threads: int, device: str, log: Path) -> subprocess.Popen:
    cmd = step.command(threads, device)
    argv = [sys.executable, "-m", MODULES[cmd[0]], *cmd[1:]]
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), PYTHONUNBUFFERED="1")
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "ab") as f:
        f.write(f"$ {' '.join(cmd)}\n".encode())
        return subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT, env=env, start_new_session=True)


def _last_line(log: Path) -> str:
    try:
        lines = [x for x in log.read_text(errors="replace").splitlines() if x.strip()]
    except OSError:
        return ""
    errors = [x for x in lines if x.startswith("error:")]
    return (errors or lines or [""])[-1].strip()


def run_steps(
    steps: list[Step],
    out: Path,
    state: BenchmarkState,
    jobs: int = 1,
    device: str = "cpu",
    on_event: Callable[[str, Step, float], None] | None = None,
) -> dict[str, float]:
    """Run the unfinished ``steps`` (module doc); returns each run step's wall time (s).

    ``on_event(kind, step, seconds)`` is called with kind "skip", "start" or "done".
    Raises :class:`StepFailed` once the running steps have ended after a failure.
    """
    threads = step_threads(steps, jobs)
    write_commands(steps, out / "commands.sh", threads, device)
    pending = []
    for s in steps:
        if state.finished(s):
            if on_event:
                on_event("skip", s, state.steps[s.name].get("seconds", 0.0))
        else:
            pending.append(s)
    finished = {s.name for s in steps if state.finished(s)}
    running: dict[str, tuple[Step, subprocess.Popen, float]] = {}
    times: dict[str, float] = {}
    failure: str | None = None
    try:
        while pending or running:
            ready = [s for s in pending if all(a in finished for a in s.after)] if failure is None else []
            for s in ready[: max(0, jobs - len(running))]:
                pending.remove(s)
                running[s.name] = (
                    s,
                    _child(s, threads[s.name], device, out / "logs" / f"{s.name}.log"),
                    time.perf_counter(),
                )
                if on_event:
                    on_event("start", s, 0.0)
            if not running:
                if failure is None and pending:
                    raise StepFailed(f"steps {', '.join(s.name for s in pending)} wait on steps that never ran")
                break
            time.sleep(0.2)
            for name, (s, proc, t0) in list(running.items()):
                code = proc.poll()
                if code is None:
                    continue
                del running[name]
                seconds = time.perf_counter() - t0
                if code != 0:
                    log = out / "logs" / f"{name}.log"
                    failure = failure or (
                        f"step {name} failed (exit {code}): {_last_line(log)} (full output: "
                        f"{log}); fix it and re-run the same command to go on"
                    )
                    continue
                times[name] = seconds
                finished.add(name)
                state.mark(s, seconds)
                if on_event:
                    on_event("done", s, seconds)
    except BaseException:
        for _, proc, _ in running.values():
            _stop(proc)
        raise
    if failure:
        raise StepFailed(failure)
    return times


def _stop(proc: subprocess.Popen) -> None:
    """Interrupt a step's process group (its own workers too), then kill what is left."""
    try:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=20)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
