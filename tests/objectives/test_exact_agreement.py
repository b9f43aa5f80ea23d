"""Sample estimates of R_C, D_C, R_S and the surrogate agree with the exact tabular values.

Batches are iid draws from μ of the behaviour policy on the finite-MDP env, so every
estimate is an average of iid terms: it must lie within 4 standard errors of the exact
value, and the standard error must shrink as 1/√N.
"""

from __future__ import annotations

import math

import pytest
import torch
from helpers import policy_of, random_logits, stationary_batch, tabular_actor

from torchrl_mirror.exact import R_C, R_S, FiniteMDP
from torchrl_mirror.objectives import (
    ConditionalDivergenceLoss,
    ConditionalEntropyLoss,
    ShannonEntropyLoss,
    SurrogateLoss,
)

SIZES = (4_000, 400_000)


@pytest.fixture(scope="module")
def setting():
    mdp = FiniteMDP.garnet(6, 3, branching=2, seed=3)
    old = tabular_actor(random_logits(mdp, 0))
    new = tabular_actor(random_logits(mdp, 0) + random_logits(mdp, 1, scale=0.5))
    return mdp, old, new


def _within(values: torch.Tensor, exact: float) -> tuple[float, float]:
    values = values.double().reshape(-1)
    se = values.std().item() / math.sqrt(values.numel())
    error = abs(values.mean().item() - exact)
    assert error <= 4 * se, f"error {error:.3g} > 4 SE = {4 * se:.3g}"
    return error, se


def _check_convergence(estimate, exact: float) -> None:
    ses = []
    for seed, n in enumerate(SIZES):
        _, se = _within(estimate(n, seed), exact)
        ses.append(se)
    assert ses[1] < ses[0] / 5  # 100× the batch: about 10× smaller error bars


def test_conditional_entropy_matches_exact(setting):
    mdp, old, _ = setting
    loss = ConditionalEntropyLoss(old, coeff=1.0, reduction="none")
    exact = R_C(mdp.evaluate(policy_of(old, 6)).mu).item()

    def estimate(n, seed):
        return loss(stationary_batch(mdp, old, n, seed))["loss_conditional_entropy"].detach()

    _check_convergence(estimate, exact)


@pytest.mark.parametrize("direction", ["forward", "reverse"])
def test_conditional_divergence_matches_exact(setting, direction):
    mdp, old, new = setting
    pi_old, pi_new = policy_of(old, 6), policy_of(new, 6)
    nu_old = mdp.evaluate(pi_old).nu
    p, q = (pi_old, pi_new) if direction == "forward" else (pi_new, pi_old)
    exact = (nu_old * (p * (p / q).log()).sum(-1)).sum().item()
    loss = ConditionalDivergenceLoss(new, direction=direction, reduction="none")

    def estimate(n, seed):
        return loss(stationary_batch(mdp, old, n, seed))["loss_conditional_divergence"].detach()

    _check_convergence(estimate, exact)
    other = "reverse" if direction == "forward" else "forward"
    batch = stationary_batch(mdp, old, 1000, 9)
    a = loss(batch)["conditional_divergence"]
    b = ConditionalDivergenceLoss(new, direction=other)(batch)["conditional_divergence"]
    assert abs(a - b) > 1e-3  # the two directions are different quantities


def test_shannon_regularizer_matches_exact(setting):
    mdp, old, _ = setting
    ev = mdp.evaluate(policy_of(old, 6))
    exact = R_S(ev.mu).item()
    loss = ShannonEntropyLoss(old, n_states=6)
    log_nu = ev.nu.log()
    for seed, n in enumerate(SIZES):
        batch = stationary_batch(mdp, old, n, seed)
        estimate = loss(batch)["shannon_regularizer"].item()
        # per-sample terms of the same estimator, for its standard error
        h = -ConditionalEntropyLoss(old, coeff=1.0, reduction="none")(batch)[
            "loss_conditional_entropy"
        ]
        terms = log_nu[batch["state"]] - h.double()
        se = terms.std().item() / math.sqrt(n)
        assert abs(estimate - exact) <= 4 * se + 6 / n  # plug-in bias is O(|X|/N)


def test_surrogate_and_its_gradient_match_exact(setting):
    mdp, old, new = setting
    pi_old, pi_new = policy_of(old, 6), policy_of(new, 6)
    ev = mdp.evaluate(pi_old)
    exact = (ev.nu[:, None] * pi_new * ev.advantage).sum().item()
    loss = SurrogateLoss(new, reduction="none")

    def with_advantage(batch):
        batch["advantage"] = ev.advantage[batch["state"], batch["action"]].float().unsqueeze(-1)
        return batch

    def estimate(n, seed):
        return -loss(with_advantage(stationary_batch(mdp, old, n, seed)))["loss_surrogate"].detach()

    _check_convergence(estimate, exact)

    # ∇ surrogate at θ = θ_old is Lemma 2's gradient μ ⊙ A (tabular softmax)
    grad_loss = SurrogateLoss(old)
    weight = grad_loss.actor_network_params["module", "0", "module", "weight"]
    grads = []
    for seed in range(20):
        batch = with_advantage(stationary_batch(mdp, old, 20_000, 100 + seed))
        (g,) = torch.autograd.grad(-grad_loss(batch)["loss_surrogate"], weight)
        grads.append(g.T.double())
    grads = torch.stack(grads)
    mean, se = grads.mean(0), grads.std(0) / math.sqrt(len(grads))
    exact_grad = ev.mu * ev.advantage
    assert ((mean - exact_grad).abs() <= 4 * se + 1e-6).all()
    assert exact_grad.abs().max() > 10 * se.max()  # the test has power


def test_reps_dual_with_fixed_temperature_approaches_the_exact_reps_step(setting):
    """Minimising ĝ over a tabular V at fixed η_P approaches the exact D_S step with step
    1/η_P as N grows, up to the Jensen bias of one sampled next state inside exp(δ̂/η_P)
    (see REPSDualLoss): within 0.02 in total variation at a large batch, and closer than
    at a small one."""
    from torchrl_mirror.exact import mirror_descent_step
    from torchrl_mirror.objectives import REPSDualLoss, linear_value_network

    mdp, old, _ = setting
    pi_old = policy_of(old, 6)
    step_size = 2.0
    exact = mirror_descent_step(mdp, pi_old, step_size, "shannon")
    tv = []
    for seed, n in enumerate((2_000, 200_000)):
        batch = stationary_batch(mdp, old, n, seed)
        batch = batch.apply(lambda t: t.double() if t.is_floating_point() else t)
        value = linear_value_network(_Identity(6)).double()
        loss = REPSDualLoss(value, initial_temperature=1 / step_size, learn_temperature=False)
        loss = loss.double()
        optim = torch.optim.LBFGS(value.parameters(), lr=1, max_iter=200, tolerance_grad=1e-12,
                                  tolerance_change=1e-15, line_search_fn="strong_wolfe")

        def closure(loss=loss, batch=batch, optim=optim):
            optim.zero_grad()
            out = loss(batch)["loss_reps_dual"]
            out.backward()
            return out

        optim.step(closure)
        w = loss.weights(batch)
        counts = torch.zeros(6, 3, dtype=torch.float64)
        counts.index_put_((batch["state"], batch["action"]), w, accumulate=True)
        pi_fit = counts / counts.sum(-1, keepdim=True)  # weighted ML for a tabular policy
        tv.append(0.5 * (pi_fit - exact).abs().sum(-1).max().item())
    print(f"TV to the exact REPS step at N = 2e3, 2e5: {tv}")
    assert tv[1] < 0.02 and tv[1] < tv[0] / 3


class _Identity(torch.nn.Module):
    def __init__(self, n: int) -> None:
        super().__init__()
        self.out_features = n

    def forward(self, x):
        return x
