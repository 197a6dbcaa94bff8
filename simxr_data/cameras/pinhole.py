"""Pinhole (linear) camera: u = fx x/z + cx, v = fy y/z + cy.

Parameters [fx, fy, cx, cy] (pixels), as projectaria's Linear model and
OpenCV's camera matrix. Rays at 90 degrees or more from the axis are never valid.
"""

from __future__ import annotations

import math
from typing import ClassVar

import torch

from .base import CameraModel


class Pinhole(CameraModel):
    """Distortion-free perspective camera."""

    name: ClassVar[str] = "pinhole"
    LAYOUTS: ClassVar[dict[int, tuple[str, ...]]] = {4: ("fx", "fy", "cx", "cy")}
    MAX_RAY_ANGLE_LIMIT: ClassVar[float] = math.pi / 2

    def _distort(self, points: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        return points[..., :2] / points[..., 2:3]

    def _undistort(self, xy: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        ray = torch.cat((xy, torch.ones_like(xy[..., :1])), dim=-1)
        return ray / torch.linalg.vector_norm(ray, dim=-1, keepdim=True)
