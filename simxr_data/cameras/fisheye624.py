"""Fisheye624: projectaria's FisheyeRadTanThinPrism (Aria cameras), and Fisheye62.

With (x_r, y_r) the radial fisheye coordinates of :mod:`.radial` (six
coefficients k0..k5, theta^3 .. theta^13) and rd2 = x_r^2 + y_r^2:

    x_d = x_r + (2 x_r^2 + rd2) p0 + 2 x_r y_r p1 + s0 rd2 + s1 rd2^2
    y_d = y_r + (2 y_r^2 + rd2) p1 + 2 x_r y_r p0 + s2 rd2 + s3 rd2^2
    (u, v) = (fx x_d + cx, fy y_d + cy)

Parameter orders (projectaria's, where one focal length f = fx = fy):

* ``fisheye624``: 15 values [f, cx, cy, k0..k5, p0, p1, s0..s3] (the Aria
  calibration JSON), or 16 with [fx, fy, cx, cy, ...].
* ``fisheye62`` (no thin prism, s = 0): 11 values [f, cx, cy, k0..k5, p0, p1],
  or 12 with [fx, fy, cx, cy, ...] (UmeTrack's FishEye62 cameras; their k1..k4,
  p1, p2, k5, k6 are our k0..k3, p0, p1, k4, k5).

Unprojection: Newton on the tangential + thin-prism map (2 x 2, analytic
Jacobian), then Newton on theta_d(theta).
"""

from __future__ import annotations

from typing import ClassVar

import torch

from .base import CameraModel
from .newton import newton_solve
from .radial import radial_distort, radial_undistort

_K = ("k0", "k1", "k2", "k3", "k4", "k5")
_P = ("p0", "p1")
_S = ("s0", "s1", "s2", "s3")


def _rad_tan_prism(
    xr: torch.Tensor, p: torch.Tensor, s: torch.Tensor | None, jacobian: bool = True
) -> tuple[torch.Tensor, tuple[torch.Tensor, ...] | None]:
    """Distorted coordinates [..., 2] and (optionally) the Jacobian d(x_d, y_d)/d(x_r, y_r)
    as its entries (j00, j01, j10, j11), each [...]."""
    x, y = xr.unbind(-1)
    rd2 = x * x + y * y
    p0, p1 = p[0], p[1]
    xy2 = 2 * x * y
    xd = x + (2 * x * x + rd2) * p0 + xy2 * p1
    yd = y + (2 * y * y + rd2) * p1 + xy2 * p0
    if s is not None:
        xd = xd + (s[0] + s[1] * rd2) * rd2
        yd = yd + (s[2] + s[3] * rd2) * rd2
    if not jacobian:
        return torch.stack((xd, yd), -1), None
    j00 = 1 + 6 * p0 * x + 2 * p1 * y
    j01 = 2 * p0 * y + 2 * p1 * x
    j10 = 2 * p1 * x + 2 * p0 * y
    j11 = 1 + 6 * p1 * y + 2 * p0 * x
    if s is not None:
        gx = 2 * (s[0] + 2 * s[1] * rd2)  # d(prism_x)/d(rd2) * 2
        gy = 2 * (s[2] + 2 * s[3] * rd2)
        j00, j01 = j00 + gx * x, j01 + gx * y
        j10, j11 = j10 + gy * x, j11 + gy * y
    return torch.stack((xd, yd), -1), (j00, j01, j10, j11)


class Fisheye624(CameraModel):
    """Fisheye with 6 radial, 2 tangential and 4 thin-prism coefficients."""

    name: ClassVar[str] = "fisheye624"
    LAYOUTS: ClassVar[dict[int, tuple[str, ...]]] = {
        15: ("f", "cx", "cy", *_K, *_P, *_S),
        16: ("fx", "fy", "cx", "cy", *_K, *_P, *_S),
    }

    def _coefficients(self, d: torch.Tensor):
        return d[:6], d[6:8], (d[8:12] if d.shape[-1] == 12 else None)

    def _distort(self, points: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        k, p, s = self._coefficients(d)
        return _rad_tan_prism(radial_distort(points, k), p, s, jacobian=False)[0]

    def _undistort(self, xy: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        k, p, s = self._coefficients(d)

        def step(xr: torch.Tensor, target: torch.Tensor) -> torch.Tensor:  # -J^-1 (D(xr) - xy), J inverted analytically
            value, j = _rad_tan_prism(xr, p, s)
            rx, ry = (target - value).unbind(-1)
            a, b, c, e = j
            det = a * e - b * c
            return torch.stack((e * rx - b * ry, a * ry - c * rx), -1) / det.unsqueeze(-1)

        return radial_undistort(newton_solve(step, xy, xy, point_dims=1), k)


class Fisheye62(Fisheye624):
    """Fisheye624 without the thin prism (s0..s3 = 0)."""

    name: ClassVar[str] = "fisheye62"
    LAYOUTS: ClassVar[dict[int, tuple[str, ...]]] = {
        11: ("f", "cx", "cy", *_K, *_P),
        12: ("fx", "fy", "cx", "cy", *_K, *_P),
    }
