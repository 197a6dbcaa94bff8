"""Random lighting: how many lights, of which kind, from where, how warm and how bright.

Positions are drawn relative to the body (origin at the pelvis, world axes);
the renderer moves them with the body each frame (``Light.moved``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..randomness import choose
from ..scene.description import LIGHT_KINDS, Light
from .colour import kelvin_to_rgb

KIND_PROBABILITIES = (0.4, 0.35, 0.25)  # directional, point, spot


@dataclass(frozen=True)
class Lighting:
    """Drawn lights (positions relative to the pelvis) and the ambient level.

    ``temperatures`` (K) record each light's colour temperature; ``ambient`` is
    linear RGB.
    """

    lights: tuple[Light, ...]
    temperatures: tuple[float, ...]
    ambient: tuple[float, float, float]
    ambient_temperature: float


def _unit(azimuth: float, elevation: float) -> np.ndarray:
    return np.array(
        [math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth), math.sin(elevation)]
    )


def sample_lighting(rng: np.random.Generator) -> Lighting:
    """1-4 lights: kind, direction (mostly from above), colour temperature 2700-8000 K,
    irradiance at the body 0.3-1.6, and an ambient level 0.05-0.45."""
    lights, temps = [], []
    for _ in range(int(rng.integers(1, 5))):
        kind = choose(rng, LIGHT_KINDS, KIND_PROBABILITIES)
        temp = float(rng.uniform(2700.0, 8000.0))
        colour = kelvin_to_rgb(temp)
        irradiance = float(rng.uniform(0.3, 1.6))
        towards = _unit(rng.uniform(0, 2 * math.pi), rng.uniform(math.radians(-15), math.radians(85)))
        distance = float(rng.uniform(1.5, 5.0))
        target = np.array([0.0, 0.0, float(rng.uniform(-0.3, 0.5))])  # around the trunk
        position = target + distance * towards
        direction = tuple(float(v) for v in -towards)
        if kind == "directional":
            light = Light(kind, colour, irradiance, direction)
        else:
            outer = float(rng.uniform(math.radians(20), math.radians(50)))
            cone = (outer * float(rng.uniform(0.5, 0.9)), outer)
            light = Light(kind, colour, irradiance * distance**2, direction, tuple(float(v) for v in position), cone)
        lights.append(light)
        temps.append(temp)
    amb_temp = float(rng.uniform(3000.0, 9000.0))
    level = float(rng.uniform(0.05, 0.45))
    ambient = tuple(level * c for c in kelvin_to_rgb(amb_temp))
    return Lighting(tuple(lights), tuple(temps), ambient, amb_temp)
