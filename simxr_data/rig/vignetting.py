"""Measured vignetting of a rig's cameras: one radial gain profile about the principal point.

A profile gives the gain (1 = no fall-off) at samples of the normalised radius
ρ = r / (half the image diagonal), r the distance in pixels from the camera's
principal point, pixel centres at integer coordinates. Normalised so, one profile
serves every size of the image (``Rig.rescaled``) and the image turned upright
(``upright_rig``: the radius and the diagonal do not change). Between samples the
gain is linear; beyond the last sample it stays at the last value (the shipped Aria
profile ends at the cameras' valid radius, where the renderer masks pixels anyway).
Files: JSON, read by :func:`simxr_data.rig.schema.profile_from_dict`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..cameras import CameraModel

PROFILE_SCHEMA = "simxr-vignetting/1"


@dataclass(frozen=True)
class VignettingProfile:
    """Gain against normalised radius (see the module docstring)."""

    #: the profile as the rig file names it (a shipped name or a path)
    name: str
    #: normalised radii ρ of the samples, increasing from 0
    radius: tuple[float, ...]
    #: gain at each radius, in [0, 1]
    gain: tuple[float, ...]
    description: str = ""
    source: str = ""

    def gain_at(self, rho: np.ndarray) -> np.ndarray:
        """Gain at normalised radii ``rho`` (any shape; float64)."""
        return np.interp(rho, self.radius, self.gain)

    def gain_image(self, camera: CameraModel) -> np.ndarray:
        """Gain of every pixel of ``camera``'s image: [h, w] float32 in [0, 1]."""
        w, h = camera.size
        cx, cy = camera.principal_point
        u = np.arange(w, dtype=np.float64) - cx
        v = np.arange(h, dtype=np.float64) - cy
        rho = np.hypot(u[None, :], v[:, None]) / (0.5 * math.hypot(w, h))
        return self.gain_at(rho).astype(np.float32)
