r"""Conjugate gradient for A x = b with A symmetric positive definite, given A v products.

TRPO's search direction solves F s = g (F the Fisher matrix, g the surrogate gradient)
without forming F: each iteration needs one Fisher-vector product (Schulman et al. 2015,
appendix C).

Example:
    >>> import torch
    >>> A = torch.tensor([[4.0, 1.0], [1.0, 3.0]], dtype=torch.float64)
    >>> b = torch.tensor([1.0, 2.0], dtype=torch.float64)
    >>> x, info = conjugate_gradient(lambda v: A @ v, b, iterations=10)
    >>> bool(torch.allclose(A @ x, b, atol=1e-12))
    True
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import torch

__all__ = ["conjugate_gradient", "CGInfo"]


class CGInfo(NamedTuple):
    """iterations: products used; residual: ‖b − A x‖ at the end."""

    iterations: int
    residual: float


def conjugate_gradient(
    Avp: Callable[[torch.Tensor], torch.Tensor],
    b: torch.Tensor,
    iterations: int = 10,
    residual_tol: float = 1e-10,
) -> tuple[torch.Tensor, CGInfo]:
    """Solve A x = b from x = 0 with at most ``iterations`` products ``Avp(v) = A v``.

    Stops early when ‖r‖² ≤ ``residual_tol``. Non-finite products stop the iteration
    and return the current x (the caller checks it).
    """
    if iterations < 1:
        raise ValueError(f"iterations must be ≥ 1, got {iterations}")
    x = torch.zeros_like(b)
    r = b.clone()
    p = b.clone()
    rr = r @ r
    used = 0
    for used in range(1, iterations + 1):  # noqa: B007
        if rr <= residual_tol:
            used -= 1
            break
        Ap = Avp(p)
        pAp = p @ Ap
        if not torch.isfinite(pAp) or pAp <= 0:
            break
        alpha = rr / pAp
        x = x + alpha * p
        r = r - alpha * Ap
        rr_new = r @ r
        p = r + (rr_new / rr) * p
        rr = rr_new
    return x, CGInfo(used, rr.sqrt().item())
