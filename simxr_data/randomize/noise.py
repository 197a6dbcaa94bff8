"""Lattice value noise: smooth random fields over the plane and over space, from a seed.

A field is random values at the integer lattice points, hashed from the
point's coordinates and the seed (so any point is evaluated on its own, with
no table and no singular point), blended with a smoothstep between lattice
points. Values in [0, 1); mean 0.5. Used for procedural textures (plane
coordinates in metres over a cell size) and backgrounds (unit directions, so
the field is continuous on the whole sphere).
"""

from __future__ import annotations

import numba
import numpy as np

_M32 = np.uint64(0xFFFFFFFF)


def _start(seed: int) -> np.uint64:
    return np.uint64((int(seed) * 0x9E3779B9) & 0xFFFFFFFF)


def lattice_hash(seed: int, *coords: np.ndarray) -> np.ndarray:
    """A value in [0, 1) float32 for each integer lattice point (``coords``: one to three int
    arrays of one shape), different for every seed (a multiply-xorshift mix of 32-bit
    integers)."""
    arrays = np.broadcast_arrays(*(np.asarray(c, np.int64) for c in coords))
    flat = np.zeros((3, arrays[0].size), np.int64)
    for k, a in enumerate(arrays):
        flat[k] = a.ravel()
    return _hash_points(_start(seed), flat, len(arrays)).reshape(arrays[0].shape)


# Compiled (numba) kernels: integer mixing is exact, and the float steps run in the order the
# formulas are written, each in float32, so they give what the same steps in NumPy give.
@numba.njit(cache=True, inline="always")
def _hash(h, c0, c1, c2, n):
    """The 32-bit mix of lattice point (c0, c1, c2)'s first ``n`` coordinates into ``h``, as a
    value in [0, 1) float32. Integers are held in uint64 and cut to 32 bits after every step."""
    for k in range(n):
        c = c0 if k == 0 else (c1 if k == 1 else c2)
        p = np.uint64(0x8DA6B343) if k == 0 else (np.uint64(0xD8163841) if k == 1 else np.uint64(0xCB1AB31F))
        h ^= (np.uint64(c & 0xFFFFFFFF) * p) & _M32
        h ^= h >> np.uint64(13)
        h = (h * np.uint64(0x5BD1E995)) & _M32
        h ^= h >> np.uint64(15)
    return np.float32(h >> np.uint64(8)) * np.float32(1.0 / (1 << 24))


@numba.njit(cache=True, nogil=True)
def _hash_points(h0, coords, n):
    out = np.empty(coords.shape[1], np.float32)
    for i in range(coords.shape[1]):
        out[i] = _hash(h0, coords[0, i], coords[1, i], coords[2, i], n)
    return out


@numba.njit(cache=True, inline="always")
def _smooth(f):
    return f * f * (np.float32(3.0) - np.float32(2.0) * f)


@numba.njit(cache=True, nogil=True)
def _noise_2d(u, v, h0):
    out = np.empty(u.size, np.float32)
    for i in range(u.size):
        fu_, fv_ = np.floor(u[i]), np.floor(v[i])
        fu, fv = _smooth(np.float32(u[i] - fu_)), _smooth(np.float32(v[i] - fv_))
        iu, iv = np.int64(fu_), np.int64(fv_)
        a, b = _hash(h0, iu, iv, 0, 2), _hash(h0, iu + 1, iv, 0, 2)
        c, d = _hash(h0, iu, iv + 1, 0, 2), _hash(h0, iu + 1, iv + 1, 0, 2)
        top = a + fu * (b - a)
        out[i] = top + fv * (c + fu * (d - c) - top)
    return out


@numba.njit(cache=True, nogil=True)
def _noise_3d(x, y, z, h0):
    out = np.empty(x.size, np.float32)
    one = np.float32(1.0)
    for i in range(x.size):
        fx_, fy_, fz_ = np.floor(x[i]), np.floor(y[i]), np.floor(z[i])
        f0, f1, f2 = _smooth(np.float32(x[i] - fx_)), _smooth(np.float32(y[i] - fy_)), _smooth(np.float32(z[i] - fz_))
        ix, iy, iz = np.int64(fx_), np.int64(fy_), np.int64(fz_)
        total = np.float32(0.0)
        for dx in range(2):
            wx = f0 if dx else one - f0
            for dy in range(2):
                wy = f1 if dy else one - f1
                for dz in range(2):
                    wz = f2 if dz else one - f2
                    total += wx * wy * wz * _hash(h0, ix + dx, iy + dy, iz + dz, 3)
        out[i] = total
    return out


def _flat(*arrays: np.ndarray) -> list[np.ndarray]:
    """The arrays broadcast to one shape, each flattened (contiguous, its own float dtype)."""
    return [np.ascontiguousarray(a).ravel() for a in np.broadcast_arrays(*arrays)]


def value_noise_2d(u: np.ndarray, v: np.ndarray, seed: int) -> np.ndarray:
    """Noise at plane points (u, v) in lattice units (one cell = 1), float32 in [0, 1)."""
    shape = np.broadcast_shapes(np.shape(u), np.shape(v))
    return _noise_2d(*_flat(np.asarray(u), np.asarray(v)), _start(seed)).reshape(shape)


def value_noise_3d(x: np.ndarray, y: np.ndarray, z: np.ndarray, seed: int) -> np.ndarray:
    """Noise at points (x, y, z) in lattice units, float32 in [0, 1)."""
    shape = np.broadcast_shapes(np.shape(x), np.shape(y), np.shape(z))
    return _noise_3d(*_flat(np.asarray(x), np.asarray(y), np.asarray(z)), _start(seed)).reshape(shape)


def fractal_noise_2d(u: np.ndarray, v: np.ndarray, seed: int, octaves: int = 3) -> np.ndarray:
    """Octaves of :func:`value_noise_2d` (each twice the frequency, half the amplitude),
    normalised to [0, 1)."""
    total, amp, norm = np.zeros(np.shape(u), np.float32), 1.0, 0.0
    for k in range(octaves):
        total += np.float32(amp) * value_noise_2d(u * 2**k, v * 2**k, seed + 7919 * k)
        norm += amp
        amp *= 0.5
    return total / np.float32(norm)
