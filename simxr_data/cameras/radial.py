"""The fisheye radial part shared by KB4 and Fisheye624 (equidistant + odd polynomial).

For a camera-frame point (x, y, z): rho = sqrt(x^2 + y^2), theta = atan2(rho, z)
(the ray angle from the optical axis, valid beyond 90 degrees), and

    theta_d = theta (1 + k0 theta^2 + k1 theta^4 + ... ),
    (x_r, y_r) = theta_d (x, y) / rho.

For z > 0 this equals OpenCV's and projectaria's a = x/z, theta = atan(|a|).
"""

from __future__ import annotations

import math

import torch

from .newton import newton_solve


def odd_polynomial(theta: torch.Tensor, k: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """theta_d = theta (1 + sum_i k_i theta^(2i+2)) and d theta_d / d theta."""
    t2 = theta * theta
    poly = torch.ones_like(theta)
    deriv = torch.ones_like(theta)
    power = t2
    for i in range(k.shape[-1]):
        poly = poly + k[i] * power
        deriv = deriv + (2 * i + 3) * k[i] * power
        power = power * t2
    return theta * poly, deriv


def radial_distort(points: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
    """Camera-frame points [..., 3] -> radially distorted coordinates (x_r, y_r) [..., 2]."""
    x, y, z = points.unbind(-1)
    r2 = x * x + y * y
    on_axis = r2 <= 1e-18 * z * z  # within 1e-9 rad of the axis: theta_d / rho -> 1 / z
    rho = torch.sqrt(torch.where(on_axis, torch.ones_like(r2), r2))  # safe for autograd
    theta_d, _ = odd_polynomial(torch.atan2(rho, z), k)
    scale = torch.where(on_axis, 1.0 / z, theta_d / rho)
    return torch.stack((x * scale, y * scale), dim=-1)


def theta_from_distorted(theta_d: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
    """Invert theta_d(theta) by Newton's method from theta = theta_d, theta kept in [0, pi]."""

    def step(theta: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        value, deriv = odd_polynomial(theta, k)
        return (target - value) / deriv

    return newton_solve(step, theta_d, theta_d, clamp=lambda t: t.clamp(0.0, math.pi))


def radial_undistort(xr: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
    """Radially distorted coordinates [..., 2] -> unit rays [..., 3]."""
    d2 = (xr * xr).sum(-1)
    on_axis = d2 <= 1e-24
    theta_d = torch.sqrt(torch.where(on_axis, torch.ones_like(d2), d2))
    theta = theta_from_distorted(theta_d, k)
    s = torch.where(on_axis, torch.ones_like(d2), torch.sin(theta) / theta_d)
    z = torch.where(on_axis, torch.ones_like(d2), torch.cos(theta))
    return torch.cat((xr * s.unsqueeze(-1), z.unsqueeze(-1)), dim=-1)
