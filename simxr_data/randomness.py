"""The one source of randomness: generators seeded from (global seed, keys...).

Every random draw in the toolkit comes from :func:`rng_for`, so any item
(a clip, a sequence, a frame) can be reproduced alone and two runs with the
same arguments give the same bytes. Keys may be ints or strings; strings are
hashed with CRC32 (stable across processes, unlike ``hash``).
"""

from __future__ import annotations

import zlib

import numpy as np


def _key(k: int | str) -> int:
    if isinstance(k, str):
        return zlib.crc32(k.encode("utf-8"))
    if int(k) < 0:
        raise ValueError(f"random keys must be non-negative, got {k}")
    return int(k)


def rng_for(seed: int, *keys: int | str) -> np.random.Generator:
    """A numpy Generator determined by ``seed`` and ``keys`` only."""
    return np.random.default_rng(np.random.SeedSequence([_key(seed), *map(_key, keys)]))
