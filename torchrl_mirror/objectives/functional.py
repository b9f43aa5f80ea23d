r"""Pure tensor functions behind the LossModules: entropy, KL, surrogate, REPS dual.

Each returns per-example values (the caller reduces) and, where useful, a small named
tuple of extras — the layering of TorchRL's ``generalized_advantage_estimate`` under
``GAE``.

Example:
    >>> import torch
    >>> from torch.distributions import Categorical
    >>> p = Categorical(logits=torch.tensor([[0.0, 0.0]]))
    >>> q = Categorical(logits=torch.tensor([[0.0, 1e4]]))   # extreme logits stay finite
    >>> kl = kl_divergence(p, q)
    >>> bool(torch.isfinite(kl).all() and (kl >= 0).all())
    True
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import distributions as D

__all__ = [
    "is_discrete",
    "entropy",
    "kl_divergence",
    "importance_weighted_surrogate",
    "SurrogateExtras",
    "reps_dual",
    "RepsDualExtras",
]


def is_discrete(dist: D.Distribution) -> bool:
    """True for categorical-like distributions (Categorical, OneHotCategorical, masked)."""
    return isinstance(dist, (D.Categorical, D.OneHotCategorical))


def _log_probs(dist: D.Distribution) -> torch.Tensor:
    return torch.log_softmax(dist.logits, -1)


def entropy(dist: D.Distribution, samples: int = 1) -> torch.Tensor:
    r"""H(π(·|x)) per state, shape ``dist.batch_shape``.

    Exact for categorical distributions (masked actions, π = 0 exactly, contribute 0;
    logits up to ±1e4 are fine; a NaN probability stays NaN), analytic where
    torch.distributions implements it, and otherwise the Monte-Carlo estimate
    −(1/n) Σ log π(a_i|x), a_i ∼ π (reparameterised when possible, so it carries a
    gradient), with n = ``samples``.
    """
    if is_discrete(dist):
        logp = _log_probs(dist)
        p = logp.exp()
        return -torch.where(p == 0, torch.zeros_like(p), p * logp).sum(-1)  # NaN stays
    try:
        return dist.entropy()
    except NotImplementedError:
        pass
    if samples < 1:
        raise ValueError(f"samples must be ≥ 1 for a Monte-Carlo entropy, got {samples}")
    x = dist.rsample((samples,)) if dist.has_rsample else dist.sample((samples,))
    return -dist.log_prob(x).mean(0)


def _nonnegative(kl: torch.Tensor) -> torch.Tensor:
    """Clamp round-off below 0 in the value only: the gradient (and the Hessian at
    p = q, the Fisher matrix TRPO needs) stays that of the exact expression."""
    return kl + (kl.clamp_min(0.0) - kl).detach()


def kl_divergence(p: D.Distribution, q: D.Distribution, samples: int = 1) -> torch.Tensor:
    r"""KL(p‖q) per state, shape ``p.batch_shape``, never negative.

    Exact for categorical distributions — Σ_a p (log p − log q) with 0·log 0 = 0, so
    masked actions and logits up to ±1e4 stay finite, and a NaN probability stays
    NaN — analytic where torch.distributions registers the pair, and otherwise the
    Monte-Carlo estimate (1/n) Σ log p(x_i) − log q(x_i), x_i ∼ p (reparameterised when
    possible).
    """
    if is_discrete(p) and is_discrete(q):
        logp, logq = _log_probs(p), _log_probs(q)
        prob = logp.exp()
        terms = torch.where(prob == 0, torch.zeros_like(prob), prob * (logp - logq))
        return _nonnegative(terms.sum(-1))
    try:
        return _nonnegative(D.kl_divergence(p, q))
    except NotImplementedError:
        pass
    if samples < 1:
        raise ValueError(f"samples must be ≥ 1 for a Monte-Carlo KL, got {samples}")
    x = p.rsample((samples,)) if p.has_rsample else p.sample((samples,))
    return (p.log_prob(x) - q.log_prob(x)).mean(0)


class SurrogateExtras(NamedTuple):
    """Diagnostics of :func:`importance_weighted_surrogate` (detached)."""

    ratio: torch.Tensor
    approx_kl: torch.Tensor


def importance_weighted_surrogate(
    log_prob: torch.Tensor, behaviour_log_prob: torch.Tensor, advantage: torch.Tensor
) -> tuple[torch.Tensor, SurrogateExtras]:
    r"""Per-example surrogate π_θ(a|s)/q(a|s) · Â(s, a) (report eq. 43).

    Its gradient at θ = θ_old is the policy gradient of Lemma 2 (report eq. 11).

    Args:
        log_prob: log π_θ(a_i|s_i), with gradient.
        behaviour_log_prob: log q(a_i|s_i) of the policy that collected the batch.
        advantage: Â_i, same shape.

    Returns:
        (ratio · Â, extras) where extras.approx_kl is the per-example k3 estimate of
        KL(q‖π_θ): (r − 1) − log r.
    """
    log_ratio = log_prob - behaviour_log_prob.detach()
    ratio = log_ratio.exp()
    with torch.no_grad():
        approx_kl = (ratio - 1) - log_ratio
    return ratio * advantage.detach(), SurrogateExtras(ratio.detach(), approx_kl)


class RepsDualExtras(NamedTuple):
    """Diagnostics of :func:`reps_dual` (detached).

    Attributes:
        weights: normalised sample weights w_i / Σ w, w_i = exp(δ_i/η_P).
        kl: realised KL of the reweighted batch against the batch,
            Σ w̃ log(N w̃) — the D_S(μ_{k+1}‖q) that the bound ε constrains.
        ess: effective sample size (Σ w)² / Σ w², as a fraction of N.
    """

    weights: torch.Tensor
    kl: torch.Tensor
    ess: torch.Tensor


def reps_dual(
    bellman_error: torch.Tensor, temperature: torch.Tensor, epsilon: torch.Tensor | float
) -> tuple[torch.Tensor, RepsDualExtras]:
    r"""The sample REPS dual (Peters, Mülling & Altün 2010), temperature η_P = 1/η:

        ĝ(V, η_P) = η_P ε + η_P log (1/N) Σ_i exp(δ̂_i / η_P),

    with δ̂_i = r_i + V(s'_i) − V(s_i). Computed with a max-shifted log-sum-exp, so
    rewards scaled by 1e6 stay finite. Minimise over (V, η_P > 0); the weights
    w_i ∝ exp(δ̂_i/η_P) then give the weighted maximum-likelihood policy fit.

    Args:
        bellman_error: δ̂, shape [N] (with gradient to V).
        temperature: η_P > 0 (0-d tensor, with gradient if learned).
        epsilon: the bound ε on D_S(μ‖q).

    Returns:
        (ĝ, extras).
    """
    n = bellman_error.numel()
    scaled = bellman_error.reshape(-1) / temperature
    log_mean = torch.logsumexp(scaled, 0) - torch.log(torch.tensor(float(n), dtype=scaled.dtype))
    value = temperature * epsilon + temperature * log_mean
    with torch.no_grad():
        weights = torch.softmax(scaled.detach(), 0)
        kl = (weights * torch.log(weights * n).where(weights > 0, torch.zeros_like(weights))).sum()
        ess = 1.0 / (n * (weights**2).sum())
    return value, RepsDualExtras(weights, kl, ess)
