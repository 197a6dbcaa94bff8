"""Process pools for the simulator: one MuJoCo humanoid per worker process.

``fork`` where the platform has it (workers start at once and inherit the
imported modules; no ``if __name__ == "__main__"`` guard is needed in scripts),
``spawn`` elsewhere. Each worker limits torch to one thread so that N workers
use N cores.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable
from typing import Any


def _context() -> mp.context.BaseContext:
    return mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")


def _init(initializer: Callable | None, args: tuple) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import sys

    if "torch" in sys.modules:  # only if already imported: importing it costs seconds
        sys.modules["torch"].set_num_threads(1)
    if initializer is not None:
        initializer(*args)


def process_pool(workers: int, initializer: Callable | None = None, initargs: tuple = ()) -> Any:
    """A multiprocessing pool of ``workers`` processes running ``initializer(*initargs)`` first."""
    return _context().Pool(workers, _init, (initializer, initargs))


def context() -> mp.context.BaseContext:
    """The start-method context used for the simulator's worker processes."""
    return _context()
