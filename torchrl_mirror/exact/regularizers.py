r"""The regularizers and Bregman divergences of the unified view, on tabular μ.

Report eqs. 28–31 (Neu, Jonsson & Gómez 2017, §3):

* R_S(μ) = Σ_{x,a} μ(x,a) log μ(x,a) — negative Shannon entropy of μ (eq. 28);
* R_C(μ) = Σ_{x,a} μ(x,a) log π_μ(a|x) = −E_{x∼ν_μ}[H(π_μ(·|x))] — negative conditional
  entropy (eq. 29);
* D_S(μ‖μ') = Σ μ log(μ/μ') — the Bregman divergence of R_S, the KL of joint
  distributions (eq. 30);
* D_C(μ‖μ') = Σ_x ν_μ(x) KL(π_μ(·|x) ‖ π_μ'(·|x)) — the Bregman divergence of R_C,
  weighted by the *new* state distribution ν_μ (eq. 31).

All use the convention 0 log 0 = 0. μ has shape [X, A].

Example:
    >>> import torch
    >>> mu = torch.full((2, 3), 1 / 6, dtype=torch.float64)
    >>> import math
    >>> abs(float(conditional_regularizer(mu)) + math.log(3)) < 1e-12
    True
    >>> float(shannon_divergence(mu, mu))
    0.0
"""

from __future__ import annotations

import torch

__all__ = [
    "shannon_regularizer",
    "conditional_regularizer",
    "shannon_divergence",
    "conditional_divergence",
    "policy_of",
    "R_S",
    "R_C",
    "D_S",
    "D_C",
]


def policy_of(mu: torch.Tensor) -> torch.Tensor:
    r"""π_μ(a|x) = μ(x,a) / ν_μ(x); uniform in states with ν_μ(x) = 0."""
    nu = mu.sum(-1, keepdim=True)
    uniform = torch.full_like(mu, 1.0 / mu.shape[-1])
    return torch.where(nu > 0, mu / nu.clamp_min(torch.finfo(mu.dtype).tiny), uniform)


def shannon_regularizer(mu: torch.Tensor) -> torch.Tensor:
    r"""R_S(μ) = Σ μ log μ (report eq. 28)."""
    return torch.xlogy(mu, mu).sum()


def conditional_regularizer(mu: torch.Tensor) -> torch.Tensor:
    r"""R_C(μ) = Σ μ log π_μ = −E_{x∼ν_μ} H(π_μ(·|x)) (report eq. 29)."""
    return torch.xlogy(mu, policy_of(mu)).sum()


def shannon_divergence(mu: torch.Tensor, mu_ref: torch.Tensor) -> torch.Tensor:
    r"""D_S(μ‖μ') = Σ μ log(μ/μ') (report eq. 30); +inf if μ is not absolutely continuous
    with respect to μ'."""
    return (torch.xlogy(mu, mu) - torch.xlogy(mu, mu_ref)).sum()


def conditional_divergence(mu: torch.Tensor, mu_ref: torch.Tensor) -> torch.Tensor:
    r"""D_C(μ‖μ') = Σ_x ν_μ(x) KL(π_μ(·|x) ‖ π_μ'(·|x)) (report eq. 31)."""
    return (torch.xlogy(mu, policy_of(mu)) - torch.xlogy(mu, policy_of(mu_ref))).sum()


# The report's names.
R_S = shannon_regularizer
"""R_S, the report's name for :func:`shannon_regularizer` (eq. 28)."""
R_C = conditional_regularizer
"""R_C, the report's name for :func:`conditional_regularizer` (eq. 29)."""
D_S = shannon_divergence
"""D_S, the report's name for :func:`shannon_divergence` (eq. 30)."""
D_C = conditional_divergence
"""D_C, the report's name for :func:`conditional_divergence` (eq. 31)."""
