r"""One exact step of mirror descent or dual averaging on a known finite MDP.

Mirror descent (report eq. 24): μ_{k+1} = argmax_{μ∈Δ} ρ(μ) − D(μ‖μ_k)/η.
Dual averaging (report eq. 27; ρ is linear, so its averaged gradient is r):
μ_{k+1} = argmax_{μ∈Δ} ρ(μ) − R(μ)/η_k.

* ``mirror_descent_step(..., "shannon")``: exact REPS (eq. 32), via
  :func:`solve_reps_dual`;
* ``mirror_descent_step(..., "conditional")``: exact TRPO with the unified-view KL
  (eq. 35), via :func:`solve_soft_bellman`;
* ``mirror_descent_step(..., "conditional", linearized=True)``: eq. 36, MDP-E /
  tabular natural policy gradient, closed form;
* ``dual_averaging_step(..., "conditional")``: A3C's regularized problem (eqs. 37–38),
  :func:`solve_soft_bellman` with a uniform prior;
* ``dual_averaging_step(..., "shannon")``: DA with R_S, :func:`solve_reps_dual` with a
  uniform q.

Here η is the *step size* (an inverse temperature): the report's η in eqs. 32–36 is 1/η.

Example:
    >>> from torchrl_mirror.exact import FiniteMDP
    >>> mdp = FiniteMDP.garnet(6, 3, branching=2, seed=0)
    >>> pi = mdp.uniform_policy()
    >>> nxt = mirror_descent_step(mdp, pi, step_size=1.0, divergence="conditional")
    >>> bool(mdp.evaluate(nxt).rho > mdp.evaluate(pi).rho)
    True
"""

from __future__ import annotations

import torch

from torchrl_mirror.exact.mdp import FiniteMDP
from torchrl_mirror.exact.reps import solve_reps_dual
from torchrl_mirror.exact.soft_bellman import solve_soft_bellman

__all__ = ["mirror_descent_step", "dual_averaging_step", "linearized_step", "DIVERGENCES"]

DIVERGENCES = ("shannon", "conditional")
"""The regularizer families of the exact steps: ``"shannon"`` (R_S / D_S, on μ) and
``"conditional"`` (R_C / D_C, on the policy)."""


def _check_kind(name: str, value: str) -> str:
    if value not in DIVERGENCES:
        raise ValueError(f"{name} must be one of {DIVERGENCES}, got {value!r}")
    return value


def _check_step_size(step_size: float) -> float:
    if not (float(step_size) > 0 and float(step_size) < float("inf")):
        raise ValueError(f"step_size must be a positive finite number, got {step_size}")
    return float(step_size)


def _checked_implied_policy(
    mdp: FiniteMDP, logits: torch.Tensor, mu: torch.Tensor
) -> torch.Tensor:
    """The policy implied by a REPS dual solution, checked against the dual's μ.

    The dual determines V only where μ has mass; in states whose mass underflows, the
    implied policy could be arbitrary. Its exact stationary μ must reproduce the dual's.
    """
    pi = torch.softmax(logits, -1)
    error = (mdp.evaluate(pi).mu - mu).abs().max().item()
    if error > 1e-8:
        raise RuntimeError(
            f"the REPS dual's μ and the stationary μ of its implied policy differ by "
            f"{error:.3g}: the step is too ill-conditioned for float64 (try a smaller "
            "step_size or a smaller MDP)"
        )
    return pi


def linearized_step(mdp: FiniteMDP, pi: torch.Tensor, step_size: float) -> torch.Tensor:
    r"""π_{k+1}(a|x) ∝ π_k(a|x) exp(η A^{π_k}(x,a)) (report eq. 36 with its η = 1/step_size).

    Mirror descent with D_C where the new ν is replaced by the old ν_k: the MDP-E
    experts update (Even-Dar, Kakade & Mansour 2009), tabular natural policy gradient.
    """
    step_size = _check_step_size(step_size)
    pi = mdp.check_policy(pi)
    advantage = mdp.evaluate(pi).advantage
    return torch.softmax(torch.log(pi) + step_size * advantage, -1)


def mirror_descent_step(
    mdp: FiniteMDP,
    pi: torch.Tensor,
    step_size: float,
    divergence: str = "conditional",
    linearized: bool = False,
) -> torch.Tensor:
    r"""One exact mirror-descent step from policy ``pi`` (report eq. 24).

    Args:
        mdp: the known MDP.
        pi: the current policy π_k, shape [X, A].
        step_size: η > 0.
        divergence: ``"shannon"`` (D_S, exact REPS) or ``"conditional"`` (D_C, exact TRPO).
        linearized: with D_C, use the old state distribution ν_k (closed form, eq. 36).

    Returns:
        π_{k+1}, shape [X, A], rows summing to 1.
    """
    _check_kind("divergence", divergence)
    step_size = _check_step_size(step_size)
    pi = mdp.check_policy(pi)
    if linearized:
        if divergence != "conditional":
            raise ValueError(
                "linearized=True is the closed form of the D_C step; it needs "
                "divergence='conditional'"
            )
        return linearized_step(mdp, pi, step_size)
    if divergence == "conditional":
        return solve_soft_bellman(mdp, pi, step_size).pi
    ev = mdp.evaluate(pi)
    sol = solve_reps_dual(mdp, ev.mu, step_size, initial_values=ev.bias)
    return _checked_implied_policy(mdp, torch.log(pi) + sol.policy_logits, sol.mu)


def dual_averaging_step(
    mdp: FiniteMDP, step_size: float, regularizer: str = "conditional"
) -> torch.Tensor:
    r"""The regularized optimum argmax_{μ∈Δ} ρ(μ) − R(μ)/η (report eq. 27).

    Args:
        mdp: the known MDP.
        step_size: the weight η_k > 0 of the k-th dual-averaging problem.
        regularizer: ``"conditional"`` (R_C, exact A3C fix of eq. 38) or ``"shannon"`` (R_S).

    Returns:
        The optimal policy of the regularized problem, shape [X, A].
    """
    _check_kind("regularizer", regularizer)
    step_size = _check_step_size(step_size)
    if regularizer == "conditional":
        return solve_soft_bellman(mdp, mdp.uniform_policy(), step_size).pi
    uniform_joint = torch.full_like(mdp.r, 1.0 / mdp.r.numel())
    sol = solve_reps_dual(mdp, uniform_joint, step_size)
    return _checked_implied_policy(mdp, sol.policy_logits, sol.mu)
