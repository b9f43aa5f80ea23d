r"""The exact conditional-entropy step: an average-reward soft Bellman fixed point.

Mirror descent with D_C (exact TRPO, report eq. 35) and dual averaging with R_C (exact
A3C, eqs. 37–38) both solve

    max_{μ∈Δ} ρ(μ) − (1/η) D_C(μ ‖ μ_p)

for a prior policy p (p = π_k for mirror descent, p uniform for dual averaging, since
D_C(μ‖μ_uniform) = R_C(μ) + log|A|). Because D_C is weighted by the *new* ν, there is no
closed form in A^{π_k}; the optimum is the fixed point

    V(x) + λ = (1/η) log Σ_a p(a|x) exp(η (r(x,a) + Σ_y P(y|x,a) V(y)))      (∗)

with π(a|x) = p(a|x) exp(η (r − λ + P V − V)(x,a)) and λ = ρ(μ) − D_C(μ‖μ_p)/η, the
regularized optimal value.

(∗) is solved by Newton's method. Its Jacobian in V is I − P_π for the current
soft-greedy π, so each Newton step is one exact evaluation (the Poisson equation) of π
under the regularized reward r − (1/η) log(π/p): soft policy iteration, which improves
λ monotonically and converges quadratically — a handful of linear solves of size |X|+1,
where relative soft value iteration needs hundreds of sweeps at a mixing rate near 1.

Example:
    >>> from torchrl_mirror.exact import FiniteMDP
    >>> mdp = FiniteMDP.garnet(8, 3, branching=2, seed=1)
    >>> sol = solve_soft_bellman(mdp, mdp.uniform_policy(), step_size=2.0)
    >>> bool(sol.residual < 1e-10)
    True
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from torchrl_mirror.exact.mdp import FiniteMDP

__all__ = ["solve_soft_bellman", "SoftBellmanSolution"]


@dataclass(frozen=True)
class SoftBellmanSolution:
    """Result of :func:`solve_soft_bellman`.

    Attributes:
        values: V solving (∗), normalised ⟨ν, V⟩ = 0, shape [X].
        gain: λ = ρ(μ) − D_C(μ‖μ_p)/η, the regularized optimal value.
        pi: the optimal policy π ∝ p exp(η (r + P V)), shape [X, A].
        iterations: Newton (soft policy iteration) steps used.
        residual: max_x |V(x) + λ − (T V)(x)| at the returned V.
    """

    values: torch.Tensor
    gain: torch.Tensor
    pi: torch.Tensor
    iterations: int
    residual: float


def solve_soft_bellman(
    mdp: FiniteMDP,
    prior: torch.Tensor,
    step_size: float,
    tol: float = 1e-12,
    max_iterations: int = 100,
) -> SoftBellmanSolution:
    r"""Solve the average-reward soft Bellman equation (∗) with prior ``prior``.

    Args:
        mdp: the known MDP.
        prior: p, a policy [X, A] (π_k for mirror descent, uniform for dual averaging).
        step_size: η > 0 (inverse temperature).
        tol: stop when the Bellman residual (sup norm) is below
            ``tol · max(1, max|r|) · max(1, 1/η)`` (the backup's round-off grows as 1/η).
        max_iterations: Newton steps before giving up with ``RuntimeError``.
    """
    step_size = float(step_size)
    if not (step_size > 0 and step_size < float("inf")):
        raise ValueError(f"step_size must be a positive finite number, got {step_size}")
    prior = mdp.check_policy(prior)
    log_prior = torch.log(prior)
    # (T V)(x) = (1/η) logsumexp(log p + η Q) carries a round-off of about eps/η.
    threshold = tol * max(1.0, mdp.r.abs().max().item()) * max(1.0, 1.0 / step_size)

    def soft_greedy(V: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        logits = log_prior + step_size * (mdp.r + mdp.next_value(V))
        backup = torch.logsumexp(logits, -1) / step_size  # (T V)(x)
        return torch.softmax(logits, -1), backup, logits

    _, gain, V = mdp.solve_poisson(prior, (prior * mdp.r).sum(-1))
    best = float("inf")
    iterations = 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007
        pi, backup, _ = soft_greedy(V)
        residual = (V + gain - backup).abs().max().item()
        if residual <= threshold:
            break
        if residual >= best and residual < 1e3 * threshold:
            break  # round-off floor reached
        best = min(best, residual)
        # Newton: (I − P_π) V' + λ' = T V − P_π V, i.e. evaluate π under r − KL/η.
        reward = backup - mdp.transition_matrix(pi) @ V
        _, gain, V = mdp.solve_poisson(pi, reward)
    pi, backup, _ = soft_greedy(V)
    residual = (V + gain - backup).abs().max().item()
    if residual > 1e3 * threshold:
        raise RuntimeError(
            f"soft Bellman iteration did not converge: residual {residual:.3g} after "
            f"{iterations} Newton steps (step_size={step_size})"
        )
    return SoftBellmanSolution(values=V, gain=gain, pi=pi, iterations=iterations, residual=residual)
