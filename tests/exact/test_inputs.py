"""Bad inputs get a ValueError that names the problem; identities of the regularizers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from torchrl_mirror.exact import (
    D_C,
    D_S,
    R_C,
    R_S,
    FiniteMDP,
    StepSizeSchedule,
    dual_averaging_step,
    mirror_descent_step,
    solve_reps_dual,
)


def _valid():
    P = np.full((3, 2, 3), 1 / 3)
    r = np.zeros((3, 2))
    return P, r


def test_accepts_numpy_and_torch():
    P, r = _valid()
    a, b = FiniteMDP(P, r), FiniteMDP(torch.tensor(P), torch.tensor(r))
    assert a.P.dtype == torch.float64 and torch.equal(a.P, b.P)


@pytest.mark.parametrize(
    "make,match",
    [
        (lambda P, r: (P[:, :, :2], r), r"P must have shape \[X, A, X\]"),
        (lambda P, r: (P[0], r), r"P must have shape \[X, A, X\]"),
        (lambda P, r: (P, r[:2]), r"r must have shape \[X, A\]"),
        (lambda P, r: (P * np.where(np.arange(3) == 0, -1, 1), r), r"negative entries"),
        (lambda P, r: (P * 1.01, r), r"rows must sum to 1"),
        (lambda P, r: (P, np.where(np.eye(3, 2) > 0, np.nan, r)), r"non-finite"),
        (lambda P, r: (P, np.where(np.eye(3, 2) > 0, np.inf, r)), r"non-finite"),
        (lambda P, r: (np.where(np.ones_like(P) > 0, np.nan, P), r), r"P has non-finite"),
        (lambda P, r: ("not an array", r), r"P must be a numeric array"),
    ],
    ids=["P-wrong-last-dim", "P-2d", "r-shape", "negative", "row-sum", "nan-r", "inf-r",
         "nan-P", "non-numeric"],
)
def test_bad_mdp_raises(make, match):
    P, r = make(*_valid())
    with pytest.raises(ValueError, match=match):
        FiniteMDP(P, r)


def test_row_sum_tolerance_is_1e9():
    P, r = _valid()
    P = P.copy()
    P[0, 0, 0] += 5e-10
    FiniteMDP(P, r)  # within tolerance
    P[0, 0, 0] += 2e-9
    with pytest.raises(ValueError, match=r"sum\(P\[0, 0, :\]\)"):
        FiniteMDP(P, r)


def test_multichain_policy_is_rejected_at_evaluation():
    # two absorbing states under action 0; action 1 mixes
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = P[1, 0, 1] = 1.0
    P[:, 1, :] = 0.5
    mdp = FiniteMDP(P, np.eye(2))
    stay = torch.tensor([[1.0, 0.0], [1.0, 0.0]], dtype=torch.float64)
    with pytest.raises(ValueError, match="unique stationary distribution"):
        mdp.evaluate(stay)
    with pytest.raises(ValueError, match="unique stationary distribution"):
        mirror_descent_step(mdp, stay, 1.0, "conditional", linearized=True)
    mdp.evaluate(mdp.uniform_policy())  # the mixing policy is fine


@pytest.mark.parametrize(
    "pi,match",
    [
        (torch.full((3, 3), 1 / 3), r"policy must have shape"),
        (torch.tensor([[1.5, -0.5]] * 3), r"negative"),
        (torch.tensor([[0.6, 0.6]] * 3), r"rows must sum to 1"),
        (torch.tensor([[float("nan"), 1.0]] * 3), r"non-finite"),
    ],
)
def test_bad_policy_raises(pi, match):
    mdp = FiniteMDP(*_valid())
    with pytest.raises(ValueError, match=match):
        mdp.evaluate(pi)
    with pytest.raises(ValueError, match=match):
        mirror_descent_step(mdp, pi, 1.0)


@pytest.mark.parametrize("step", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_step_size_raises(step):
    mdp = FiniteMDP.garnet(4, 2, 2, seed=0)
    pi = mdp.uniform_policy()
    for divergence in ("shannon", "conditional"):
        with pytest.raises(ValueError, match="step_size"):
            mirror_descent_step(mdp, pi, step, divergence)
        with pytest.raises(ValueError, match="step_size"):
            dual_averaging_step(mdp, step, divergence)


def test_bad_names_raise():
    mdp = FiniteMDP.garnet(4, 2, 2, seed=0)
    with pytest.raises(ValueError, match="divergence must be one of"):
        mirror_descent_step(mdp, mdp.uniform_policy(), 1.0, "kl")
    with pytest.raises(ValueError, match="regularizer must be one of"):
        dual_averaging_step(mdp, 1.0, "entropy")
    with pytest.raises(ValueError, match="linearized=True"):
        mirror_descent_step(mdp, mdp.uniform_policy(), 1.0, "shannon", linearized=True)
    with pytest.raises(ValueError, match="reference"):
        solve_reps_dual(mdp, -torch.ones(4, 2, dtype=torch.float64), 1.0)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"n_states": 0, "n_actions": 2, "branching": 1}, "n_states"),
        ({"n_states": 3, "n_actions": 2, "branching": 4}, "branching"),
        ({"n_states": 3, "n_actions": 2, "branching": 1, "teleport": 1.5}, "teleport"),
    ],
)
def test_bad_garnet_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FiniteMDP.garnet(seed=0, **kwargs)


def test_schedules():
    assert [StepSizeSchedule("linear", 0.5)(k) for k in (1, 2, 3)] == [0.5, 1.0, 1.5]
    assert StepSizeSchedule("constant", 2.0).cumulative(5) == 10.0
    assert StepSizeSchedule("geometric", 1.0, ratio=3.0).cumulative(3) == 13.0
    with pytest.raises(ValueError, match="schedule kind"):
        StepSizeSchedule("cosine")
    with pytest.raises(ValueError, match="step_size"):
        StepSizeSchedule("constant", 0.0)
    with pytest.raises(ValueError, match="ratio"):
        StepSizeSchedule("geometric", 1.0, ratio=1.0)
    with pytest.raises(ValueError, match="starts at 1"):
        StepSizeSchedule()(0)


def test_regularizer_identities(garnet):
    X, A = garnet.n_states, garnet.n_actions
    g = torch.Generator().manual_seed(7)
    mu = torch.rand(X, A, generator=g, dtype=torch.float64)
    mu /= mu.sum()
    mu_ref = torch.rand(X, A, generator=g, dtype=torch.float64)
    mu_ref /= mu_ref.sum()
    uniform_policy_mu = mu_ref.sum(-1, keepdim=True).expand(X, A) / A
    # D_C(μ‖μ') depends on μ' only through its policy: for a uniform policy it is R_C + log A
    assert abs((D_C(mu, uniform_policy_mu) - (R_C(mu) + math.log(A))).item()) < 1e-12
    # D_S against the uniform joint distribution is R_S + log(XA)
    uniform = torch.full_like(mu, 1 / (X * A))
    assert abs((D_S(mu, uniform) - (R_S(mu) + math.log(X * A))).item()) < 1e-12
    # divergences are non-negative, zero at equality; chain rule D_S = KL(ν‖ν') + D_C
    assert D_S(mu, mu_ref) > 0 and D_C(mu, mu_ref) > 0
    assert abs(D_S(mu, mu).item()) < 1e-15 and abs(D_C(mu, mu).item()) < 1e-15
    nu, nu_ref = mu.sum(-1), mu_ref.sum(-1)
    kl_nu = (nu * torch.log(nu / nu_ref)).sum()
    assert abs((D_S(mu, mu_ref) - kl_nu - D_C(mu, mu_ref)).item()) < 1e-12
    # R_C = −E_ν H(π): bounded by [−log A, 0]
    assert -math.log(A) - 1e-12 <= R_C(mu).item() <= 0
    # 0 log 0 = 0, and a missing support gives +inf divergence
    sparse = mu.clone()
    sparse[0] = 0.0
    assert torch.isfinite(R_S(sparse)) and torch.isfinite(R_C(sparse))
    assert D_S(mu, sparse) == float("inf")


def test_low_precision_and_list_policies_are_accepted():
    mdp = FiniteMDP.garnet(20, 4, 3, seed=0)
    pi32 = torch.softmax(torch.randn(20, 4, generator=torch.Generator().manual_seed(0)), -1)
    ev32 = mdp.evaluate(pi32)
    ev64 = mdp.evaluate(pi32.double() / pi32.double().sum(-1, keepdim=True))
    assert abs((ev32.rho - ev64.rho).item()) < 1e-12
    assert abs(mdp.evaluate([[0.25] * 4] * 20).rho - mdp.evaluate(mdp.uniform_policy()).rho) < 1e-15
    with pytest.raises(ValueError, match="within 1e-05"):
        mdp.evaluate(pi32 * 1.01)


def test_differentiable_policy_is_still_checked():
    mdp = FiniteMDP.garnet(5, 2, 2, seed=0)
    theta = torch.zeros(5, 3, dtype=torch.float64, requires_grad=True)
    with pytest.raises(ValueError, match="policy must have shape"):
        mdp.evaluate(torch.softmax(theta, -1))
    bad = torch.full((5, 2), 0.4, dtype=torch.float64, requires_grad=True)
    with pytest.raises(ValueError, match="rows must sum to 1"):
        mdp.evaluate(bad)


def test_multichain_mdp_solve_names_the_assumption():
    P = np.zeros((2, 1, 2))
    P[0, 0, 0] = P[1, 0, 1] = 1.0
    with pytest.raises(ValueError, match="several recurrent classes"):
        FiniteMDP(P, np.array([[0.0], [1.0]])).solve()


def test_builder_arguments_must_be_integers():
    with pytest.raises(ValueError, match="n_states must be an integer"):
        FiniteMDP.garnet(5.5, 2, 1, seed=0)
    with pytest.raises(ValueError, match="n_states must be an integer"):
        FiniteMDP.river_swim(6.0)
    with pytest.warns(UserWarning, match="7\\^n"):
        FiniteMDP.river_swim(20)


@pytest.mark.parametrize("step", [1e-8, 1e-6])
def test_tiny_steps_barely_move_the_policy(step):
    mdp = FiniteMDP.garnet(30, 4, 3, seed=0)
    pi = mdp.uniform_policy()
    for divergence in ("shannon", "conditional"):
        nxt = mirror_descent_step(mdp, pi, step, divergence)
        assert (nxt - pi).abs().max() < 10 * step


def test_ill_conditioned_reps_step_raises_instead_of_answering_wrong():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mdp = FiniteMDP.river_swim(30)
    with pytest.raises(RuntimeError, match="ill-conditioned|did not converge"):
        mirror_descent_step(mdp, mdp.uniform_policy(), 1024.0, "shannon")
