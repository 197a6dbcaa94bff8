"""Clothing, skin and hair: per-vertex albedo of the body from an :class:`Outfit`.

The body mesh is unclothed (Anny); garments are regions of its surface
(top: trunk and arms down to the sleeve length; bottom: hips and legs down
to the trouser length; shoes: the feet), each with a colour pair and a
procedural pattern evaluated as a *solid* texture at the vertices' rest-pose
positions (metres), so patterns follow the body without UV seams. Hair is the
scalp above a sloping hairline; eyes and the mouth's inside get fixed albedos.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..body.model import LIMB_ARM, LIMB_LEG, SURFACE_EYE, SURFACE_INNER, RiggedBody
from ..randomness import choose, rng_for
from ..scene.description import Surface
from ..skeleton import JOINT_INDEX
from .colour import HAIR_COLOURS, SKIN_TONES, jitter, random_colour

PATTERNS = ("solid", "stripes", "checks", "noise", "prints")
_TRUNK = [JOINT_INDEX[n] for n in ("Pelvis", "Torso", "Spine", "Chest", "L_Thorax", "R_Thorax")]
_FEET = [JOINT_INDEX[n] for n in ("L_Ankle", "L_Toe", "R_Ankle", "R_Toe")]
EYE_ALBEDO = (0.75, 0.75, 0.72)
INNER_ALBEDO = (0.35, 0.10, 0.10)

Colour = tuple[float, float, float]


@dataclass(frozen=True)
class Garment:
    """One garment's look: ``pattern`` mixes ``colour`` and ``colour2`` over the surface.

    ``scale`` (m) is the stripe period, check size, noise cell or print dot
    radius; ``direction`` (unit, rest-pose frame) orients stripes and checks;
    ``texture_seed`` draws the noise grid and print positions.
    """

    pattern: str
    colour: Colour
    colour2: Colour
    scale: float
    direction: tuple[float, float, float]
    phase: float
    texture_seed: int
    specular: float


@dataclass(frozen=True)
class Outfit:
    """Everything the body's appearance is drawn from.

    ``sleeve`` and ``trousers`` are coverage along the arm (0 shoulder .. 1 wrist)
    and leg (0 hip .. 1 ankle); ``shoe_top`` is where shoes start along the leg;
    ``waist`` (m) moves the waistline from the Torso joint's height; the hairline
    lies ``hairline`` m above the Head joint at its own x and drops by
    ``hair_slope`` m per m towards the back.
    """

    top: Garment
    bottom: Garment
    shoes: Garment
    sleeve: float
    trousers: float
    shoe_top: float
    waist: float
    skin: Colour
    hair: Colour
    hairline: float
    hair_slope: float
    bald: bool


def _garment(rng: np.random.Generator, dark: bool = False) -> Garment:
    pattern = choose(rng, PATTERNS, [0.3, 0.2, 0.15, 0.2, 0.15])
    d = rng.normal(size=3)
    c1 = random_colour(rng)
    c2 = random_colour(rng)
    if dark:
        c1 = tuple(v * 0.5 for v in c1)
    return Garment(
        pattern=pattern,
        colour=c1,
        colour2=c2,
        scale=float(rng.uniform(0.015, 0.12)),
        direction=tuple(float(v) for v in d / np.linalg.norm(d)),
        phase=float(rng.uniform(0, 1)),
        texture_seed=int(rng.integers(0, 2**31 - 1)),
        specular=float(rng.uniform(0.0, 0.15)),
    )


def sample_outfit(rng: np.random.Generator) -> Outfit:
    """Draw an outfit, skin tone and hair (the order of draws is part of the format)."""
    top, bottom, shoes = _garment(rng), _garment(rng), _garment(rng, dark=True)
    skin = jitter(SKIN_TONES[rng.integers(len(SKIN_TONES))], rng)
    hair = jitter(HAIR_COLOURS[rng.integers(len(HAIR_COLOURS))], rng, 0.15)
    return Outfit(
        top=top,
        bottom=bottom,
        shoes=shoes,
        sleeve=float(choose(rng, [rng.uniform(0.0, 0.15), rng.uniform(0.25, 0.55), rng.uniform(0.9, 1.02)])),
        trousers=float(choose(rng, [rng.uniform(0.2, 0.45), rng.uniform(0.85, 1.0)], [0.3, 0.7])),
        shoe_top=float(rng.uniform(0.9, 0.98)),
        waist=float(rng.uniform(-0.06, 0.04)),
        skin=skin,
        hair=hair,
        hairline=float(rng.uniform(0.07, 0.11)),
        hair_slope=float(rng.uniform(0.2, 1.2)),
        bald=bool(rng.uniform() < 0.1),
    )


# ------------------------------------------------------------------ patterns
def _square(x: np.ndarray, sharpness: float = 6.0) -> np.ndarray:
    """Soft square wave in [0, 1] of period 1 (soft edges avoid aliasing)."""
    return np.clip(0.5 + sharpness * np.sin(2 * np.pi * x) / np.pi, 0.0, 1.0)


def _value_noise(p: np.ndarray, cell: float, rng: np.random.Generator) -> np.ndarray:
    """Trilinearly interpolated random grid values in [0, 1] at points [N, 3] (m)."""
    q = (p - p.min(axis=0)) / np.float32(cell)
    n = np.floor(q.max(axis=0)).astype(int) + 2
    grid = rng.uniform(size=tuple(n)).astype(np.float32).ravel()
    i = np.floor(q).astype(np.int64)
    f = q - i
    f = f * f * (3 - 2 * f)
    base = (i[:, 0] * n[1] + i[:, 1]) * n[2] + i[:, 2]  # flat index of the cell's lower corner
    out = np.zeros(len(p), np.float32)
    for dx in (0, 1):
        wx = f[:, 0] if dx else 1 - f[:, 0]
        for dy in (0, 1):
            wxy = wx * (f[:, 1] if dy else 1 - f[:, 1])
            corner = base + (dx * n[1] + dy) * n[2]
            out += wxy * ((1 - f[:, 2]) * grid[corner] + f[:, 2] * grid[corner + 1])
    return out


def pattern_mix(g: Garment, p: np.ndarray) -> np.ndarray:
    """Weight [N] of ``colour2`` at rest-pose points ``p`` [N, 3] (float32, m) for garment ``g``."""
    d = np.asarray(g.direction, p.dtype)
    if g.pattern == "solid" or len(p) == 0:
        return np.zeros(len(p), p.dtype)
    if g.pattern == "stripes":
        return _square(p @ d / g.scale + g.phase)
    if g.pattern == "checks":
        e = np.cross(d, [0.0, 0.0, 1.0] if abs(d[2]) < 0.9 else [1.0, 0.0, 0.0]).astype(p.dtype)
        e /= np.linalg.norm(e)
        a, b = _square(p @ d / (2 * g.scale) + g.phase), _square(p @ e / (2 * g.scale))
        return a * (1 - b) + b * (1 - a)
    rng = rng_for(g.texture_seed, "garment-texture")
    if g.pattern == "noise":
        return np.clip((_value_noise(p, g.scale, rng) - 0.5) * 2.5 + 0.5, 0.0, 1.0)
    if g.pattern == "prints":
        centres = p[rng.integers(len(p), size=min(60, len(p)))]
        # squared distance to the nearest centre, |p|^2 - 2 p.c + |c|^2 through one matrix
        # product, laid out [centre, point] so the minimum runs over rows (vectorised; over
        # each point's 60 columns it costs twice as much), in place (exact: a - 2 b == -2 b + a)
        d2 = centres @ p.T
        d2 *= -2.0
        d2 += (centres * centres).sum(1)[:, None]
        d2 = d2.min(axis=0) + (p * p).sum(1)
        return np.clip((np.float32(g.scale**2) - d2) / np.float32(0.3 * g.scale**2), 0.0, 1.0)
    raise ValueError(f"unknown pattern {g.pattern!r}")


# ------------------------------------------------------------------ regions
@dataclass(frozen=True, eq=False)
class _BodyRegions:
    """What the garment regions of one body are cut from (outfit-independent, per vertex)."""

    trunk: np.ndarray
    arm: np.ndarray
    leg: np.ndarray
    feet: np.ndarray
    head: np.ndarray
    eye: np.ndarray
    inner: np.ndarray
    waist_z: float  # rest-pose height of the Torso joint (m, pelvis at the origin)
    head_offset: np.ndarray  # [V, 3] rest position minus the Head joint (m)
    rest: np.ndarray  # [V, 3] float32 rest positions (m), where patterns are evaluated


@functools.lru_cache(maxsize=8)
def _regions(body: RiggedBody) -> _BodyRegions:
    s = body.surface
    rest = body.skeleton.rest_positions()
    return _BodyRegions(
        trunk=np.isin(s.group, _TRUNK),
        arm=s.limb == LIMB_ARM,
        leg=s.limb == LIMB_LEG,
        feet=np.isin(s.group, _FEET),
        head=s.group == JOINT_INDEX["Head"],
        eye=s.surface == SURFACE_EYE,
        inner=s.surface == SURFACE_INNER,
        waist_z=float(rest[JOINT_INDEX["Torso"], 2]),
        head_offset=s.rest_position - rest[JOINT_INDEX["Head"]],
        rest=s.rest_position.astype(np.float32),
    )


def garment_masks(body: RiggedBody, o: Outfit) -> dict[str, np.ndarray]:
    """Boolean vertex masks of the regions: top, bottom, shoes, hair, eye, inner (skin: the rest)."""
    s, r = body.surface, _regions(body)
    waist_z = r.waist_z + o.waist
    z = s.rest_position[:, 2]
    shoes = r.leg & ((s.along >= o.shoe_top) | r.feet)
    bottom = ((r.trunk & (z < waist_z)) | (r.leg & (s.along <= o.trousers))) & ~shoes
    top = ((r.trunk & (z >= waist_z)) | (r.arm & (s.along <= o.sleeve))) & ~bottom
    q = r.head_offset
    hair = r.head & (q[:, 2] > o.hairline + o.hair_slope * q[:, 0]) & (not o.bald)
    plain = ~(r.eye | r.inner)
    return {
        "top": top & plain,
        "bottom": bottom & plain,
        "shoes": shoes & plain,
        "hair": hair & plain,
        "eye": r.eye,
        "inner": r.inner,
    }


def body_surface(body: RiggedBody, o: Outfit) -> Surface:
    """Per-vertex albedo and specular weight of ``body`` dressed in ``o`` (float32)."""
    V = body.num_vertices
    albedo = np.empty((V, 3), np.float32)
    albedo[:] = o.skin
    specular = np.full(V, 0.12, np.float32)
    regions = {k: np.flatnonzero(m) for k, m in garment_masks(body, o).items()}  # indices: faster writes
    p = _regions(body).rest
    for name in ("top", "bottom", "shoes"):
        g: Garment = getattr(o, name)
        idx = regions[name]
        t = pattern_mix(g, p[idx])[:, None]
        c1 = np.asarray(g.colour, np.float32)
        albedo[idx] = c1 + t * (np.asarray(g.colour2, np.float32) - c1)
        specular[idx] = g.specular
    for name, colour, spec in (("hair", o.hair, 0.2), ("eye", EYE_ALBEDO, 0.6), ("inner", INNER_ALBEDO, None)):
        albedo[regions[name]] = colour
        if spec is not None:
            specular[regions[name]] = spec
    return Surface(albedo, specular)
