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
    step: Callable[[torch.Tensor], torch.Tensor],
    x0: torch.Tensor,
    clamp: Callable[[torch.Tensor], torch.Tensor] | None = None,
    max_iterations: int = MAX_ITERATIONS,
) -> torch.Tensor:
    """Solve F(x) = 0 elementwise from ``x0``.

    ``step(x)`` returns the Newton update -J(x)^-1 F(x) (same shape as x).
    ``clamp`` keeps iterates inside the domain where F is monotone.
    Elements whose step is NaN (inputs far outside a model's domain) do not
    hold up convergence; they come back as NaN or garbage and are caught by the
    caller's validity mask.
    """
    tol = TOLERANCE.get(x0.dtype, 1e-6)
    with torch.no_grad():
        x = x0.detach()
        for _ in range(max_iterations):
            dx = step(x)
            x = x + dx
            if clamp is not None:
                x = clamp(x)
            if not bool((dx.abs() > tol).any()):
                break
    x = x + step(x)  # differentiable step (see module doc)
    return x if clamp is None else clamp(x)
