"""``simxr-bench run``: the whole benchmark from one command.

:mod:`.scales` says how big each step is, :mod:`.plan` which commands run in
which order, :mod:`.runner` runs them resumably; :func:`run_benchmark` ties
the three together.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .plan import Step, plan
from .runner import BenchmarkState, Identity, run_steps
from .scales import SCALES


def benchmark_steps(
    scale: str, rig: str, out: str | Path, seed: int = 0, motions: str | None = None, seeds: int | None = None
) -> list[Step]:
    """The plan of a benchmark into folder ``out`` (see :mod:`.plan`)."""
    return plan(SCALES[scale], rig, Path(out), seed, motions, seeds)


def run_benchmark(
    scale: str,
    rig: str,
    out: str | Path,
    seed: int = 0,
    motions: str | None = None,
    jobs: int = 1,
    device: str = "cpu",
    on_event: Callable[[str, Step, float], None] | None = None,
    seeds: int | None = None,
) -> dict[str, float]:
    """Render, train, evaluate and report at ``scale`` into ``out``, every run with ``seeds``
    training seeds (the scale's by default); resumes a folder of the same scale, rig, seed and
    motion source (more seeds add runs). Returns the wall time (s) of each step run now."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    state = BenchmarkState(out, Identity(scale, rig, seed, motions))
    state.save()
    return run_steps(benchmark_steps(scale, rig, out, seed, motions, seeds), out, state, jobs, device, on_event)
