"""Lattice value noise: smooth random fields over the plane and over space, from a seed.

A field is random values at the integer lattice points, hashed from the
point's coordinates and the seed (so any point is evaluated on its own, with
no table and no singular point), blended with a smoothstep between lattice
points. Values in [0, 1); mean 0.5. Used for procedural textures (plane
coordinates in metres over a cell size) and backgrounds (unit directions, so
the field is continuous on the whole sphere).
"""

from __future__ import annotations

import numpy as np

_PRIMES = (np.uint32(0x8DA6B343), np.uint32(0xD8163841), np.uint32(0xCB1AB31F))


def lattice_hash(seed: int, *coords: np.ndarray) -> np.ndarray:
    """A value in [0, 1) float32 for each integer lattice point (``coords``: int arrays of
    one shape), different for every seed (a multiply-xorshift mix of 32-bit integers)."""
    h = np.full(np.shape(coords[0]), (int(seed) * 0x9E3779B9) & 0xFFFFFFFF, np.uint32)
    for c, p in zip(coords, _PRIMES):
        h ^= c.astype(np.int64).astype(np.uint32) * p
        h ^= h >> np.uint32(13)
        h *= np.uint32(0x5BD1E995)
        h ^= h >> np.uint32(15)
    return (h >> np.uint32(8)).astype(np.float32) * np.float32(1.0 / (1 << 24))


def _smoothstep(f: np.ndarray) -> np.ndarray:
    return f * f * (np.float32(3.0) - np.float32(2.0) * f)


def value_noise_2d(u: np.ndarray, v: np.ndarray, seed: int) -> np.ndarray:
    """Noise at plane points (u, v) in lattice units (one cell = 1), float32 in [0, 1)."""
    iu, iv = np.floor(u), np.floor(v)
    fu, fv = _smoothstep((u - iu).astype(np.float32)), _smoothstep((v - iv).astype(np.float32))
    iu, iv = iu.astype(np.int64), iv.astype(np.int64)
    a, b = lattice_hash(seed, iu, iv), lattice_hash(seed, iu + 1, iv)
    c, d = lattice_hash(seed, iu, iv + 1), lattice_hash(seed, iu + 1, iv + 1)
    top = a + fu * (b - a)
    return top + fv * (c + fu * (d - c) - top)


def value_noise_3d(x: np.ndarray, y: np.ndarray, z: np.ndarray, seed: int) -> np.ndarray:
    """Noise at points (x, y, z) in lattice units, float32 in [0, 1)."""
    ix, iy, iz = np.floor(x), np.floor(y), np.floor(z)
    f = [_smoothstep((a - ia).astype(np.float32)) for a, ia in ((x, ix), (y, iy), (z, iz))]
    ix, iy, iz = ix.astype(np.int64), iy.astype(np.int64), iz.astype(np.int64)
    out = np.zeros(np.shape(x), np.float32)
    for dx in (0, 1):
        wx = f[0] if dx else 1 - f[0]
        for dy in (0, 1):
            wy = f[1] if dy else 1 - f[1]
            for dz in (0, 1):
                wz = f[2] if dz else 1 - f[2]
                out += wx * wy * wz * lattice_hash(seed, ix + dx, iy + dy, iz + dz)
    return out


def fractal_noise_2d(u: np.ndarray, v: np.ndarray, seed: int, octaves: int = 3) -> np.ndarray:
    """Octaves of :func:`value_noise_2d` (each twice the frequency, half the amplitude),
    normalised to [0, 1)."""
    total, amp, norm = np.zeros(np.shape(u), np.float32), 1.0, 0.0
    for k in range(octaves):
        total += np.float32(amp) * value_noise_2d(u * 2**k, v * 2**k, seed + 7919 * k)
        norm += amp
        amp *= 0.5
    return total / np.float32(norm)
