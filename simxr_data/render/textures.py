"""Procedural and image textures of room surfaces, evaluated point by point.

:func:`texture_albedo` gives the luma albedo of a :class:`~simxr_data.scene.description.Texture` at
plane coordinates (u, v) in metres. Each point is evaluated on its own (hashed
lattice values, :mod:`simxr_data.randomize.noise`), so the renderer can shade
exactly the points its rays hit. ``footprint`` is the size of a pixel on the
surface (m): detail finer than about two pixels fades to the mean, the way a
mip-mapped texture is filtered, so distant floors do not alias into moire.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..randomize.noise import fractal_noise_2d, lattice_hash, value_noise_2d
from ..scene.description import Texture
from ..scene.lookup import lookup

f32 = np.float32


def _fade(footprint: np.ndarray, feature: float) -> np.ndarray:
    """1 where a pixel is well below ``feature`` (m), falling to 0 by two pixels per feature."""
    return np.clip(f32(1.5) - footprint * f32(1.0 / feature), 0.0, 1.0)


def texture_albedo(tex: Texture, u: np.ndarray, v: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """Luma albedo [N] float32 in [0, 1] of ``tex`` at plane points (u, v) [N] (m), each
    seen through a pixel ``footprint`` [N] (m) wide."""
    c, s = f32(np.cos(tex.angle)), f32(np.sin(tex.angle))
    a, b = (c * u + s * v) / f32(tex.scale), (c * v - s * u) / f32(tex.scale)  # in pattern cells
    pattern = _PATTERNS[tex.kind](tex, a, b, footprint / f32(tex.scale))
    return np.clip(f32(tex.albedo) * (f32(1.0) + f32(tex.contrast) * pattern), 0.0, 1.0)


def _planks(tex: Texture, a: np.ndarray, b: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Boards one cell wide along b, 4-10 cells long, staggered; grain along the board; dark seams."""
    board = np.floor(a)
    length = f32(4.0 + 6.0 * lattice_hash(tex.seed, np.array([7]))[0])
    along = b / length + lattice_hash(tex.seed, board.astype(np.int64))
    piece = np.floor(along)
    tone = lattice_hash(tex.seed + 1, board.astype(np.int64), piece.astype(np.int64)) - f32(0.5)
    grain = value_noise_2d((a - board) * f32(3.0), b * f32(0.25), tex.seed + 2) - f32(0.5)
    seam = np.minimum(np.minimum(a - board, board + 1 - a), (along - piece) * length)
    dark = (seam < 0.04) * _fade(fp, 0.08)
    return tone * f32(1.2) + grain * f32(0.6) * _fade(fp, 0.3) - dark * f32(1.5)


def _tiles(tex: Texture, a: np.ndarray, b: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Square tiles with grout lines (lighter or darker by the seed), each tile its own tone."""
    ia, ib = np.floor(a), np.floor(b)
    tone = lattice_hash(tex.seed, ia.astype(np.int64), ib.astype(np.int64)) - f32(0.5)
    edge = np.minimum(np.minimum(a - ia, ia + 1 - a), np.minimum(b - ib, ib + 1 - b))
    grout = (edge < 0.03) * _fade(fp, 0.06)
    sign = f32(1.0) if lattice_hash(tex.seed, np.array([3]))[0] < 0.5 else f32(-1.0)
    return tone * f32(0.5) + sign * grout * f32(1.5)


def _carpet(tex: Texture, a: np.ndarray, b: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Fine fibre noise (one-cell grains) over a faint larger mottle."""
    fine = (value_noise_2d(a, b, tex.seed) - f32(0.5)) * _fade(fp, 1.0)
    return fine * f32(1.6) + (value_noise_2d(a * f32(0.1), b * f32(0.1), tex.seed + 1) - f32(0.5)) * f32(0.6)


def _concrete(tex: Texture, a: np.ndarray, b: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Blotches of one cell and finer grit."""
    blotch = fractal_noise_2d(a, b, tex.seed, octaves=3) - f32(0.5)
    grit = (value_noise_2d(a * f32(12.0), b * f32(12.0), tex.seed + 5) - f32(0.5)) * _fade(fp, 1.0 / 12.0)
    return blotch * f32(1.6) + grit * f32(0.5)


def _paint(tex: Texture, a: np.ndarray, b: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """A painted surface: slow unevenness only."""
    return (value_noise_2d(a, b, tex.seed) - f32(0.5)) * f32(0.5)


CLUTTER_OCTAVES = 5  # rectangle sizes from one cell down to 1/16 of it
CLUTTER_COVER = 0.55  # the chance that a cell of an octave holds a rectangle


def _clutter(tex: Texture, a: np.ndarray, b: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Things on a wall or a shelf (frames, books, boxes): flat-toned rectangles with sharp
    edges at every size from one cell down to 1/16 of it, the smaller in front, as in the
    dead-leaves model of natural images (Lee, Mumford and Huang, IJCV 2001), which gives
    their power-law spectrum and heavy-tailed gradients. Per octave k, each cell of side
    2^-k holds with probability :data:`CLUTTER_COVER` a rectangle of its own tone spanning
    a random part of it; a rectangle fades to what lies behind it below two pixels."""
    out = np.zeros(a.shape, f32)
    for k in range(CLUTTER_OCTAVES):
        n = f32(2.0**k)
        ia, ib = np.floor(a * n).astype(np.int64), np.floor(b * n).astype(np.int64)
        fa, fb = a * n - ia, b * n - ib
        seed = tex.seed + 101 * k
        h = [lattice_hash(seed + j, ia, ib) for j in range(6)]
        inside = (h[0] < CLUTTER_COVER) & (fa > f32(0.05) + f32(0.35) * h[1]) & (fa < f32(0.6) + f32(0.35) * h[2])
        inside &= (fb > f32(0.05) + f32(0.35) * h[3]) & (fb < f32(0.6) + f32(0.35) * h[4])
        weight = inside * _fade(fp, 1.0 / float(n))
        out += weight * ((h[5] - f32(0.5)) * f32(2.0) - out)
    return out


def _image(tex: Texture, a: np.ndarray, b: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """A user image (mean 1) repeated every cell, looked up bilinearly on a mip level whose
    pixels are about the footprint's size."""
    img = tex.image
    H, W = img.shape
    level = int(np.clip(np.log2(max(float(np.median(fp)) * W, 1.0)), 0, 6)) if fp.size else 0
    small = (
        img if level == 0 else cv2.resize(img, (max(W >> level, 1), max(H >> level, 1)), interpolation=cv2.INTER_AREA)
    )
    h, w = small.shape
    mx = (a - np.floor(a)) * f32(w) - f32(0.5)
    my = (b - np.floor(b)) * f32(h) - f32(0.5)
    return lookup(small, mx, my, cv2.BORDER_WRAP) - f32(1.0)


_PATTERNS = {
    "planks": _planks,
    "tiles": _tiles,
    "carpet": _carpet,
    "concrete": _concrete,
    "paint": _paint,
    "clutter": _clutter,
    "image": _image,
}
