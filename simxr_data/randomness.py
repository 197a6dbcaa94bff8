"""The one source of randomness: generators seeded from (global seed, keys...).

Every random draw in the toolkit comes from :func:`rng_for`, so any item
(a clip, a sequence, a frame) can be reproduced alone and two runs with the
same arguments give the same bytes. Keys may be ints or strings; strings are
hashed with CRC32 (stable across processes, unlike ``hash``).
"""

from __future__ import annotations

import bisect
import itertools
import zlib
from collections.abc import Sequence
from typing import TypeVar

import numpy as np

T = TypeVar("T")


def _key(k: int | str) -> int:
    if isinstance(k, str):
        return zlib.crc32(k.encode("utf-8"))
    if int(k) < 0:
        raise ValueError(f"random keys must be non-negative, got {k}")
    return int(k)


def rng_for(seed: int, *keys: int | str) -> np.random.Generator:
    """A numpy Generator determined by ``seed`` and ``keys`` only."""
    return np.random.default_rng(np.random.SeedSequence([_key(seed), *map(_key, keys)]))


def choose(rng: np.random.Generator, options: Sequence[T], p: Sequence[float] | None = None) -> T:
    """One of ``options``: the same draw as ``rng.choice(options, p=p)`` (same value, same
    state of ``rng`` after it), about ten times faster for the few options drawn per frame."""
    if p is None:
        return options[int(rng.integers(0, len(options)))]
    cdf = list(itertools.accumulate(float(w) for w in p))  # numpy's cumsum, in the same order
    cdf = [c / cdf[-1] for c in cdf]
    return options[bisect.bisect_right(cdf, rng.random())]
