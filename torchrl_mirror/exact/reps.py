r"""The exact REPS step: mirror descent on Δ with the Shannon divergence D_S.

The step μ_{k+1} = argmax_{μ∈Δ} ρ(μ) − D_S(μ‖q)/η (report eq. 32, with η the step size,
the inverse of the report's regularization weight) has the closed form

    μ_{k+1}(x,a) ∝ q(x,a) exp(η δ_{V*}(x,a)),   δ_V(x,a) = r(x,a) + Σ_y P(y|x,a) V(y) − V(x),

where V* minimises the convex dual

    g(V) = (1/η) log Σ_{x,a} q(x,a) exp(η δ_V(x,a)).

g is invariant to V + c (V(x0) = 0 is pinned); ∂g/∂V(y) is the inflow minus the outflow
of y under μ^V ∝ q e^{ηδ_V}, which is zero exactly when μ^V ∈ Δ. At the optimum
g(V*) = ρ(μ_{k+1}) − D_S(μ_{k+1}‖q)/η. The reference q need not lie in Δ: with q uniform
on X × A the same solver gives dual averaging with R_S.

The dual is minimised by Newton's method with the analytic Hessian
∇²g = η Bᵀ(diag w − w wᵀ)B (B = ∂δ/∂V), Levenberg–Marquardt damping and continuation
in η.

Example:
    >>> from torchrl_mirror.exact import FiniteMDP
    >>> mdp = FiniteMDP.garnet(8, 3, branching=2, seed=1)
    >>> q = mdp.evaluate(mdp.uniform_policy()).mu
    >>> sol = solve_reps_dual(mdp, q, step_size=2.0)
    >>> bool(sol.grad_norm < 1e-9)
    True
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from torchrl_mirror.exact.mdp import FiniteMDP

__all__ = ["reps_dual", "solve_reps_dual", "RepsDualSolution"]


@dataclass(frozen=True)
class RepsDualSolution:
    """Result of :func:`solve_reps_dual`.

    Attributes:
        values: the minimiser V* of the dual, V*(x0) = 0, shape [X].
        dual_value: g(V*), equal to ρ(μ) − D_S(μ‖q)/η at the optimum.
        mu: μ_{k+1} ∝ q exp(η δ_{V*}), shape [X, A].
        policy_logits: η (r + P V*), the logits that turn π_q into the implied policy
            π_{k+1} ∝ π_q exp(η (r + P V*)), shape [X, A].
        iterations: Newton iterations used.
        grad_norm: max |∂g/∂V| at the returned V (the absolute flow imbalance of μ).
    """

    values: torch.Tensor
    dual_value: torch.Tensor
    mu: torch.Tensor
    policy_logits: torch.Tensor
    iterations: int
    grad_norm: float


def _check_step_size(step_size: float) -> float:
    step_size = float(step_size)
    if not (step_size > 0 and step_size < float("inf")):
        raise ValueError(f"step_size must be a positive finite number, got {step_size}")
    return step_size


def reps_dual(
    mdp: FiniteMDP, reference: torch.Tensor, step_size: float, values: torch.Tensor
) -> torch.Tensor:
    r"""g(V) = (1/η) log Σ_{x,a} q(x,a) exp(η δ_V(x,a)) with q normalised to sum to 1,
    differentiable in ``values``."""
    step_size = _check_step_size(step_size)
    z = torch.log(reference / reference.sum()) + step_size * mdp.bellman_error(values)
    return torch.logsumexp(z.reshape(-1), 0) / step_size


def solve_reps_dual(
    mdp: FiniteMDP,
    reference: torch.Tensor,
    step_size: float,
    initial_values: torch.Tensor | None = None,
    tol: float = 1e-10,
    max_iterations: int = 2000,
) -> RepsDualSolution:
    r"""Minimise the REPS dual g(V) over V with V(x0) = 0.

    Newton's method with Levenberg–Marquardt damping on the Jacobi-scaled Hessian (so
    states of tiny mass are solved as accurately as heavy ones), from
    ``initial_values``. If that stalls — for a large step the weights are nearly one-hot
    and the Hessian nearly singular — it restarts with continuation in η: solve at a
    step small enough that exp(η δ) stays spread out, then multiply the step by 4,
    warm-starting from the previous V, until it reaches ``step_size``.

    Args:
        mdp: the known MDP.
        reference: q, a non-negative measure on X × A with positive mass, shape [X, A]
            (μ_k for mirror descent; uniform for dual averaging with R_S). It is
            normalised to sum to 1.
        step_size: η > 0, the mirror-descent step (inverse temperature).
        initial_values: a starting V, shape [X] (the bias of π_k is a good one).
        tol: converged when every state's flow imbalance |inflow − outflow| under
            μ^V is at most ``tol`` times its outflow (states with no mass at all are
            exempt). Never below the round-off floor 1e3·eps·η·span(r).
        max_iterations: Newton iterations (all stages together).

    Raises:
        RuntimeError: if ``tol`` is not reached within ``max_iterations``.
    """
    step_size = _check_step_size(step_size)
    X, A = mdp.n_states, mdp.n_actions
    if reference.shape != (X, A) or (reference < 0).any() or not torch.isfinite(reference).all():
        raise ValueError(f"reference must be a non-negative finite [X, A] = [{X}, {A}] tensor")
    if not reference.sum() > 0:
        raise ValueError("reference must have positive total mass")
    log_q = torch.log(reference.to(torch.float64) / reference.sum()).reshape(-1)
    E = torch.eye(X, dtype=torch.float64).repeat_interleave(A, dim=0)  # E[(x,a), y]
    B = mdp.P.reshape(X * A, X) - E  # δ_V = r + B V
    r = mdp.r.reshape(-1)
    eye = torch.eye(X - 1, dtype=torch.float64)
    V = torch.zeros(X, dtype=torch.float64)
    if initial_values is not None:
        V = initial_values.to(torch.float64) - initial_values[0]

    def objective(V: torch.Tensor, eta: float) -> tuple[torch.Tensor, torch.Tensor]:
        z = log_q + eta * (r + B @ V)
        return torch.logsumexp(z, 0) / eta, torch.softmax(z, 0)

    def imbalance(w: torch.Tensor) -> tuple[torch.Tensor, float]:
        """∂g/∂V (inflow − outflow) and the largest relative imbalance over x ≠ x0."""
        grad = B.T @ w
        if X == 1:
            return grad, 0.0
        outflow = E.T @ w
        relative = torch.where(
            (outflow > 0) | (grad != 0), grad.abs() / outflow.clamp_min(1e-300), 0.0
        )
        return grad, relative[1:].max().item()

    # g = logsumexp(z) / η carries a round-off of about eps·max|z| / η: at a small η the
    # logsumexp of z ≈ log q is a small difference of O(|log q|) terms, and dividing by η
    # makes that noise larger than 1e-15·|g|. A step that changes g by no more than this
    # cannot be told from a flat one.
    finite_log_q = log_q[torch.isfinite(log_q)]
    eps = torch.finfo(torch.float64).eps

    def g_noise(eta: float, g: torch.Tensor) -> float:
        scale = finite_log_q.abs().max().item() + eta * (r.max() - r.min()).abs().item()
        return 1e-15 * max(1.0, g.abs().item()) + 64 * eps * scale / eta

    def newton(V: torch.Tensor, eta: float, budget: int, tol: float) -> tuple[torch.Tensor, int]:
        g, w = objective(V, eta)
        grad, worst = imbalance(w)
        damping = 1e-8
        # Trust region in V: a change of 1/η in V changes a weight by a factor e, so
        # steps are clipped to ‖ΔV‖∞ ≤ radius ≤ 30/η.
        max_radius = 30.0 / eta
        radius = max_radius
        used = 0
        while used < budget and worst > tol:
            used += 1
            # ∇²g = η Σ w (b − b̄)(b − b̄)ᵀ, centred so it stays PSD when w concentrates;
            # Jacobi scaling S H S has a unit diagonal whatever the states' masses.
            Bc = (B[:, 1:] - grad[1:]) * w.sqrt()[:, None]
            H = eta * (Bc.T @ Bc)
            scale = H.diagonal().clamp_min(1e-300).rsqrt()
            H_scaled = scale[:, None] * H * scale[None, :]
            accepted = False
            while radius > 1e-18 / eta:
                direction = torch.zeros_like(V)
                direction[1:] = -scale * torch.linalg.solve(
                    H_scaled + damping * eye, scale * grad[1:]
                )
                length = direction.abs().max().item()
                if not length <= radius:
                    direction = direction * (radius / length) if length == length else direction
                g_new, w_new = objective(V + direction, eta)
                grad_new, worst_new = imbalance(w_new)
                # Armijo decrease, or — once g no longer resolves the decrease in float64
                # — a clearly smaller imbalance at an unchanged g (within its round-off).
                flat = (g_new - g).abs().item() <= g_noise(eta, g)
                if torch.isfinite(g_new) and (
                    g_new <= g + 1e-4 * (grad @ direction) or (flat and worst_new < 0.5 * worst)
                ):
                    accepted = True
                    break
                damping = min(damping * 10.0, 1e30)
                radius *= 0.5
            if not accepted:
                break  # no further progress is possible at this precision
            V, g, w, grad, worst = V + direction, g_new, w_new, grad_new, worst_new
            damping = max(damping / 10.0, 1e-12)
            radius = min(2.0 * radius, max_radius)
        return V, used

    # First try the target step directly from the initial V (a warm start is often
    # enough); if that stalls, restart with continuation from a small step.
    V0 = V
    # z = log q + η δ carries a round-off of about eps·η·|δ|, which bounds the relative
    # accuracy of the weights: the tolerance is never asked below that floor.
    floor = 1e3 * torch.finfo(torch.float64).eps * step_size * max(1.0, (r.max() - r.min()).item())
    tol = max(tol, floor)
    # Newton converges quadratically, so aim 100× below tol where round-off allows.
    target = tol * 1e-2
    V, iterations = newton(V0, step_size, min(30, max_iterations), target)
    g, w = objective(V, step_size)
    if imbalance(w)[1] > tol:
        spread = (r + B @ V0).max() - (r + B @ V0).min()
        eta = min(step_size, 4.0 / max(spread.item(), 1e-12))
        V = V0
        while iterations < max_iterations:
            final = eta >= step_size
            V, used = newton(V, eta, max_iterations - iterations, target if final else 1e-6)
            iterations += used
            if final:
                break
            eta = min(step_size, 4.0 * eta)
    g, w = objective(V, step_size)
    grad, worst = imbalance(w)
    if not worst <= tol:
        raise RuntimeError(
            f"REPS dual did not converge: relative flow imbalance {worst:.3g} > tol={tol:g} "
            f"after {iterations} Newton steps (step_size={step_size:g})"
        )
    return RepsDualSolution(
        values=V,
        dual_value=g,
        mu=w.reshape(X, A),
        policy_logits=step_size * (mdp.r + mdp.next_value(V)),
        iterations=iterations,
        grad_norm=grad[1:].abs().max().item() if X > 1 else 0.0,
    )
