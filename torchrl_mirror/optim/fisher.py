r"""Fisher-vector products as Hessian-vector products of the mean KL.

At θ = θ_old the Hessian of Ê_x KL(π_old ‖ π_θ) — and of KL(π_θ ‖ π_old), which has the
same second-order term — is the Fisher information F. ``F v`` costs one backward pass
through the graph of ∇KL, which is built once per step and reused by every
conjugate-gradient iteration.

Example:
    >>> import torch
    >>> theta = torch.zeros(3, requires_grad=True)
    >>> kl = (theta ** 2).sum()          # Hessian 2·I
    >>> Fv = kl_hessian_vector_product(kl, [theta], damping=0.0)
    >>> Fv(torch.ones(3)).tolist()
    [2.0, 2.0, 2.0]
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch

__all__ = ["kl_hessian_vector_product", "flat_grad"]


def flat_grad(
    value: torch.Tensor, params: Sequence[torch.Tensor], **kwargs
) -> torch.Tensor:
    """∇ value as one flat vector (zeros for parameters it does not depend on)."""
    grads = torch.autograd.grad(value, params, allow_unused=True, **kwargs)
    pairs = zip(grads, params, strict=True)
    return torch.cat([(g if g is not None else torch.zeros_like(p)).reshape(-1) for g, p in pairs])


def kl_hessian_vector_product(
    kl: torch.Tensor, params: Sequence[torch.Tensor], damping: float = 0.1
) -> Callable[[torch.Tensor], torch.Tensor]:
    """Return v ↦ (∇²KL + damping·I) v for the scalar ``kl`` (built with a graph)."""
    grad = flat_grad(kl, params, create_graph=True)

    def product(v: torch.Tensor) -> torch.Tensor:
        hv = flat_grad(grad @ v.to(grad.dtype), params, retain_graph=True)
        return hv + damping * v

    return product
