"""Exact mirror-descent and dual-averaging steps: the unified view's claims to 1e-8."""

from __future__ import annotations

import math

import pytest
import torch
from conftest import random_policy

from torchrl_mirror.exact import (
    D_C,
    D_S,
    R_C,
    R_S,
    FiniteMDP,
    StepSizeSchedule,
    dual_averaging_step,
    mirror_descent_step,
    reps_dual,
    solve_reps_dual,
    solve_soft_bellman,
)

EXACT_KINDS = [("shannon", False), ("conditional", False), ("conditional", True)]


def _rows_sum_to_one(pi: torch.Tensor) -> bool:
    return bool((pi.sum(-1) - 1).abs().max() < 1e-12 and (pi >= 0).all())


def test_reps_dual_value_equals_primal_regularized_value(garnet):
    """g(V*) = ρ(μ_{k+1}) − D_S(μ_{k+1}‖μ_k)/η, and μ_{k+1} ∈ Δ is the implied policy's μ."""
    pi = random_policy(garnet, 0)
    mu_k = garnet.evaluate(pi).mu
    for step_size in (0.3, 3.0):
        sol = solve_reps_dual(garnet, mu_k, step_size)
        pi_next = mirror_descent_step(garnet, pi, step_size, "shannon")
        ev = garnet.evaluate(pi_next)
        assert torch.allclose(ev.mu, sol.mu, atol=1e-10, rtol=0)
        primal = ev.rho - D_S(ev.mu, mu_k) / step_size
        assert abs((sol.dual_value - primal).item()) < 1e-9
        # the differentiable dual agrees with the solver and is stationary at V*
        V = sol.values.clone().requires_grad_(True)
        g = reps_dual(garnet, mu_k, step_size, V)
        (grad,) = torch.autograd.grad(g, V)
        assert abs((g - sol.dual_value).item()) < 1e-12
        assert grad.abs().max() < 1e-9
        # and V* is a minimum: moving off it increases g
        bump = torch.zeros_like(V)
        bump[-1] = 1e-3
        if garnet.n_states > 1:
            assert reps_dual(garnet, mu_k, step_size, sol.values + bump) > sol.dual_value


@pytest.mark.parametrize("shape,seed,steps", [
    ((8, 3, 2), 5, 2), ((10, 4, 3), 8, 1), ((20, 5, 4), 11, 1), ((5, 2, 1), 11, 3),
])
def test_small_reps_steps_converge(shape, seed, steps):
    """At η = 0.1 the dual g = logsumexp(z)/η carries a round-off of about eps·|log q|/η,
    above 1e-15·|g|: a last Newton step that cuts the imbalance from 2e-10 to 5e-16 was
    taken for an increase of g and refused, and these steps raised "did not converge"."""
    x, a, b = shape
    mdp = FiniteMDP.garnet(x, a, branching=b, seed=seed)
    pi = mdp.uniform_policy()
    for _ in range(steps):
        mu_k = mdp.evaluate(pi).mu
        sol = solve_reps_dual(mdp, mu_k, 0.1, initial_values=mdp.evaluate(pi).bias)
        pi = mirror_descent_step(mdp, pi, 0.1, "shannon")
        ev = mdp.evaluate(pi)
        assert torch.allclose(ev.mu, sol.mu, atol=1e-10, rtol=0)
        assert abs((sol.dual_value - (ev.rho - D_S(ev.mu, mu_k) / 0.1)).item()) < 1e-9
        assert sol.iterations < 100  # Newton's few steps, not the 2,000-step budget


def test_soft_bellman_gain_equals_primal_regularized_value(garnet):
    """λ = ρ(μ_{k+1}) − D_C(μ_{k+1}‖μ_k)/η for the exact D_C step."""
    pi = random_policy(garnet, 1)
    mu_k = garnet.evaluate(pi).mu
    for step_size in (0.3, 3.0):
        sol = solve_soft_bellman(garnet, pi, step_size)
        ev = garnet.evaluate(sol.pi)
        assert abs((sol.gain - (ev.rho - D_C(ev.mu, mu_k) / step_size)).item()) < 1e-9


def test_exact_steps_are_optimal_for_their_regularized_problem(garnet):
    """No other policy scores higher on ρ − D/η than the exact step (random rivals)."""
    pi = random_policy(garnet, 2)
    mu_k = garnet.evaluate(pi).mu
    step_size = 1.5
    for divergence, D in (("shannon", D_S), ("conditional", D_C)):
        best = garnet.evaluate(mirror_descent_step(garnet, pi, step_size, divergence))
        best_value = best.rho - D(best.mu, mu_k) / step_size
        for seed in range(5):
            rival = garnet.evaluate(random_policy(garnet, 100 + seed, concentration=0.5))
            assert rival.rho - D(rival.mu, mu_k) / step_size <= best_value + 1e-12


@pytest.mark.parametrize("divergence", ["shannon", "conditional"])
def test_mirror_descent_equals_dual_averaging_with_cumulative_step(garnet, divergence):
    """MD with η_1..η_K from μ_1 = one step with Σ η_j = DA with Σ η_j (from uniform π)."""
    steps = [0.5, 1.0, 2.0, 0.25]
    pi = garnet.uniform_policy()
    for eta in steps:
        pi = mirror_descent_step(garnet, pi, eta, divergence)
    total = sum(steps)
    one_step = mirror_descent_step(garnet, garnet.uniform_policy(), total, divergence)
    assert (pi - one_step).abs().max() < 1e-9
    if divergence == "conditional":
        # D_C(μ‖μ_uniform) = R_C(μ) + log|A|: the same problem as DA with R_C
        da = dual_averaging_step(garnet, total, "conditional")
        assert (pi - da).abs().max() < 1e-9


@pytest.mark.parametrize("divergence,linearized", EXACT_KINDS)
def test_average_reward_increases_monotonically(garnet, divergence, linearized):
    pi = garnet.uniform_policy()
    rhos = [garnet.evaluate(pi).rho.item()]
    for _ in range(8):
        pi = mirror_descent_step(garnet, pi, 1.0, divergence, linearized)
        assert _rows_sum_to_one(pi)
        rhos.append(garnet.evaluate(pi).rho.item())
    diffs = [b - a for a, b in zip(rhos, rhos[1:], strict=False)]
    assert min(diffs) >= -1e-12
    assert rhos[-1] > rhos[0]


@pytest.mark.parametrize("divergence", ["shannon", "conditional"])
def test_gap_after_constant_steps_within_bound(garnet, divergence):
    """ρ* − ρ(μ_{K+1}) ≤ D(μ*‖μ_1)/(ηK) ≤ log|A|/(ηK) for D_C from the uniform policy."""
    opt = garnet.solve()
    step_size, K = 0.5, 6
    pi = garnet.uniform_policy()
    mu_1 = garnet.evaluate(pi).mu
    for _ in range(K):
        pi = mirror_descent_step(garnet, pi, step_size, divergence)
    gap = (opt.rho - garnet.evaluate(pi).rho).item()
    D = D_S if divergence == "shannon" else D_C
    bound = D(opt.mu, mu_1).item() / (step_size * K)
    assert -1e-12 <= gap <= bound + 1e-12
    if divergence == "conditional":
        assert bound <= math.log(garnet.n_actions) / (step_size * K) + 1e-12


@pytest.mark.parametrize("divergence", ["shannon", "conditional"])
def test_geometric_steps_reach_machine_precision_gap(garnet, divergence):
    """Linear convergence: η_k = 16·2^(k−1) gets below 1e-10 within 15 steps.

    The rate is exp(−Σ η · Δ) where Δ is the gain gap between the best and second-best
    policies; on X5-A4-s1006 Δ = 2.7e-5, so a first step of 4 needs 16 steps there.
    """
    opt = garnet.solve()
    schedule = StepSizeSchedule("geometric", step_size=16.0, ratio=2.0)
    pi = garnet.uniform_policy()
    gap = float("inf")
    for k in range(1, 16):
        pi = mirror_descent_step(garnet, pi, schedule(k), divergence)
        gap = (opt.rho - garnet.evaluate(pi).rho).item()
        if gap < 1e-10:
            break
    assert gap < 1e-10


def test_linearized_step_differs_from_exact_by_second_order(garnet):
    pi = random_policy(garnet, 3)
    errors = []
    for step_size in (0.1, 0.01, 0.001):
        exact = mirror_descent_step(garnet, pi, step_size, "conditional")
        linear = mirror_descent_step(garnet, pi, step_size, "conditional", linearized=True)
        errors.append((exact - linear).abs().max().item())
    # O(η²): each tenfold smaller step shrinks the difference about a hundredfold
    assert errors[1] < errors[0] / 50 and errors[2] < errors[1] / 50
    assert errors[0] > 0  # they are different updates


@pytest.mark.parametrize("regularizer", ["shannon", "conditional"])
def test_dual_averaging_gap_bound(garnet, regularizer):
    """ρ* − ρ(μ_η) ≤ (max R − min R)/η ≤ log|A|/η (R_C), log(|X||A|)/η (R_S)."""
    opt = garnet.solve()
    X, A = garnet.n_states, garnet.n_actions
    width = math.log(A) if regularizer == "conditional" else math.log(X * A)
    previous = float("inf")
    for step_size in (0.5, 2.0, 8.0):
        pi = dual_averaging_step(garnet, step_size, regularizer)
        assert _rows_sum_to_one(pi)
        gap = (opt.rho - garnet.evaluate(pi).rho).item()
        assert -1e-12 <= gap <= width / step_size + 1e-12
        assert gap <= previous + 1e-12
        previous = gap


def test_dual_averaging_with_shannon_matches_its_objective(garnet):
    """DA with R_S maximises ρ − R_S/η: beats random rivals on that objective."""
    step_size = 1.0
    best = garnet.evaluate(dual_averaging_step(garnet, step_size, "shannon"))
    best_value = best.rho - R_S(best.mu) / step_size
    for seed in range(5):
        rival = garnet.evaluate(random_policy(garnet, 200 + seed, concentration=0.5))
        assert rival.rho - R_S(rival.mu) / step_size <= best_value + 1e-12
    best_c = garnet.evaluate(dual_averaging_step(garnet, step_size, "conditional"))
    value_c = best_c.rho - R_C(best_c.mu) / step_size
    rival = garnet.evaluate(random_policy(garnet, 300))
    assert rival.rho - R_C(rival.mu) / step_size <= value_c + 1e-12


def test_river_swim_reaches_optimum():
    mdp = FiniteMDP.river_swim(6)
    opt = mdp.solve()
    pi = mdp.uniform_policy()
    schedule = StepSizeSchedule("geometric", 4.0)
    for k in range(1, 16):
        pi = mirror_descent_step(mdp, pi, schedule(k), "conditional")
    assert (opt.rho - mdp.evaluate(pi).rho).item() < 1e-10
