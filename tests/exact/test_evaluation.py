"""Exact evaluation, the Poisson equation, Lemmas 1 and 2, and the LP optimum."""

from __future__ import annotations

import torch
from conftest import random_policy

from torchrl_mirror.exact import FiniteMDP


def test_stationary_distribution_lies_in_delta(garnet):
    pi = random_policy(garnet, 0)
    ev = garnet.evaluate(pi)
    inflow = torch.einsum("xa,xay->y", ev.mu, garnet.P)
    assert torch.allclose(ev.mu.sum(-1), inflow, atol=1e-12, rtol=0)
    assert abs(ev.mu.sum().item() - 1) < 1e-12
    assert (ev.nu >= 0).all()
    assert abs(ev.rho.item() - (ev.mu * garnet.r).sum().item()) < 1e-12


def test_poisson_equation_and_advantage(garnet):
    pi = random_policy(garnet, 1)
    ev = garnet.evaluate(pi)
    # h = r_π − ρ + P_π h (report eq. 6) and ⟨ν, h⟩ = 0
    r_pi = (pi * garnet.r).sum(-1)
    rhs = r_pi - ev.rho + garnet.transition_matrix(pi) @ ev.bias
    assert torch.allclose(ev.bias, rhs, atol=1e-10, rtol=0)
    assert abs((ev.nu @ ev.bias).item()) < 1e-10
    # Σ_a π(a|x) A^π(x, a) = 0 and Σ_a π Q = h
    assert (pi * ev.advantage).sum(-1).abs().max() < 1e-10
    assert torch.allclose((pi * ev.q).sum(-1), ev.bias, atol=1e-10, rtol=0)


def test_lemma_1_performance_difference(garnet):
    """ρ(π') − ρ(π) = Σ μ_{π'}(x,a) A^π(x,a) (report eq. 9)."""
    pi, pi_new = random_policy(garnet, 2), random_policy(garnet, 3, concentration=0.3)
    old, new = garnet.evaluate(pi), garnet.evaluate(pi_new)
    lhs = new.rho - old.rho
    rhs = (new.mu * old.advantage).sum()
    assert abs((lhs - rhs).item()) < 1e-10
    assert abs(lhs.item()) > 1e-4  # the identity is not trivially 0 = 0


def test_lemma_2_policy_gradient(garnet):
    """∇_θ ρ(π_θ) = Σ μ ∇log π_θ A^{π_θ} (report eq. 11), against autograd through ρ."""
    g = torch.Generator().manual_seed(4)
    theta = torch.randn(garnet.n_states, garnet.n_actions, generator=g, dtype=torch.float64)
    theta.requires_grad_(True)
    pi = torch.softmax(theta, -1)
    (autograd_grad,) = torch.autograd.grad(garnet.average_reward(pi), theta)

    ev = garnet.evaluate(pi.detach())
    theta2 = theta.detach().clone().requires_grad_(True)
    surrogate = (ev.mu * torch.log_softmax(theta2, -1) * ev.advantage).sum()
    (lemma_grad,) = torch.autograd.grad(surrogate, theta2)
    assert torch.allclose(autograd_grad, lemma_grad, atol=1e-8, rtol=0)
    assert autograd_grad.abs().max() > 1e-4


def test_lp_primal_equals_dual(garnet):
    opt = garnet.solve()
    assert abs(opt.primal_value - opt.dual_value) < 1e-8
    assert abs(opt.rho.item() - opt.primal_value) < 1e-8
    # the optimum is no worse than any policy, and the optimal bias satisfies the
    # relative-value-iteration bracket min(TV − V) ≤ ρ* ≤ max(TV − V) for any V
    for seed in range(3):
        assert garnet.evaluate(random_policy(garnet, seed)).rho <= opt.rho + 1e-12
    gen = torch.Generator().manual_seed(5)
    V = torch.randn(garnet.n_states, generator=gen, dtype=torch.float64)
    TV = (garnet.r + garnet.next_value(V)).max(-1).values
    assert (TV - V).min() <= opt.rho + 1e-12 <= (TV - V).max() + 2e-12
    # Bellman optimality with the dual bias: ρ* + V = max_a r + P V
    TV_opt = (garnet.r + garnet.next_value(opt.bias)).max(-1).values
    assert torch.allclose(opt.rho + opt.bias, TV_opt, atol=1e-8, rtol=0)
    assert torch.allclose(opt.pi.sum(-1), torch.ones(garnet.n_states, dtype=torch.float64))


def test_river_swim_optimum_swims_right():
    mdp = FiniteMDP.river_swim(6)
    opt = mdp.solve()
    assert torch.equal(opt.pi.argmax(-1), torch.ones(6, dtype=torch.long))
    assert opt.rho > mdp.evaluate(torch.tensor([[1.0, 0.0]] * 6, dtype=torch.float64)).rho


def test_garnet_is_reproducible_and_seeded():
    a = FiniteMDP.garnet(7, 3, 2, seed=11)
    b = FiniteMDP.garnet(7, 3, 2, seed=11)
    c = FiniteMDP.garnet(7, 3, 2, seed=12)
    assert torch.equal(a.P, b.P) and torch.equal(a.r, b.r)
    assert not torch.equal(a.P, c.P)
    # teleport ε puts at least ε/X on every transition
    assert a.P.min() >= 0.05 / 7 - 1e-15
