"""Batched Newton iteration with an implicit-function gradient.

The iterations run without autograd; one last Newton step is taken with
autograd on. At a converged root x* of F(x, y) = 0 that step is
x* - J^-1 F(x*, y), whose derivative is exactly the implicit-function gradient
dx*/dy = -J^-1 dF/dy (and likewise for parameters). So unprojection is
differentiable without unrolling the loop.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

#: convergence threshold on the largest Newton step, per dtype
TOLERANCE = {torch.float64: 1e-13, torch.float32: 2e-6, torch.float16: 1e-3, torch.bfloat16: 1e-2}
MAX_ITERATIONS = 50


def newton_solve(
    step: Callable[..., torch.Tensor],
    x0: torch.Tensor,
    *data: torch.Tensor,
    clamp: Callable[[torch.Tensor], torch.Tensor] | None = None,
    max_iterations: int = MAX_ITERATIONS,
    point_dims: int = 0,
) -> torch.Tensor:
    """Solve F(x, data) = 0 elementwise from ``x0``.

    ``step(x, *data)`` returns the Newton update -J(x)^-1 F(x) (same shape as x); it
    acts elementwise over the leading dimensions, which ``data`` (tensors, e.g. the
    targets) share with ``x0``; the last ``point_dims`` dimensions of ``x0`` are one
    unknown (e.g. 1 for 2-D points). ``clamp`` keeps iterates inside the domain where F
    is monotone.

    Each element is iterated until its own step is below the tolerance, so elements
    that settle early cost nothing more (far faster than iterating every element until
    the slowest settles: points outside a model's valid region may never settle, and
    then run to ``max_iterations`` alone). Elements whose step is NaN (inputs far
    outside a model's domain) stop at once; they come back as NaN or garbage and are
    caught by the caller's validity mask.
    """
    tol = TOLERANCE.get(x0.dtype, 1e-6)
    event = x0.shape[x0.dim() - point_dims :]
    with torch.no_grad():
        flat = x0.detach().reshape(-1, *event)  # replaced by a new tensor in the first iteration
        values = [d.detach().reshape(flat.shape[0], *d.shape[x0.dim() - point_dims :]) for d in data]
        active: torch.Tensor | None = None  # indices still iterating (None: all)
        for _ in range(max_iterations):
            x = flat if active is None else flat[active]
            dx = step(x, *(values if active is None else [v[active] for v in values]))
            x = x + dx
            if clamp is not None:
                x = clamp(x)
            moving = dx.abs() > tol
            if point_dims:
                moving = moving.flatten(1).any(1)
            if active is None:
                flat, active = x, moving.nonzero().squeeze(1)
            else:
                flat[active] = x
                active = active[moving]
            if active.numel() == 0:
                break
    x = flat.reshape(x0.shape)
    x = x + step(x, *data)  # differentiable step (see module doc)
    return x if clamp is None else clamp(x)
