"""Wall time per pipeline stage, for progress reports and the benchmark."""

from __future__ import annotations

import contextlib
import time
from collections import defaultdict
from collections.abc import Iterator

STAGES = ("posing", "shading", "rasterising", "room", "remapping", "randomising", "labels", "encoding", "writing")


class StageTimer:
    """Accumulates seconds per named stage (:data:`STAGES` and any others)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    @contextlib.contextmanager
    def stage(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] += time.perf_counter() - t0

    def merge(self, other: dict[str, float]) -> None:
        for k, v in other.items():
            self.seconds[k] += v

    def as_dict(self) -> dict[str, float]:
        return dict(self.seconds)
