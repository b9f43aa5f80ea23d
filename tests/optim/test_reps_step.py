"""The REPS step of MirrorDescent(mode="closed_form") from samples: it approaches the exact
D_S step as the batch grows (with the state-action-mean next value, also under stochastic
transitions), keeps the realised KL within ε, and stays finite on hostile batches."""

from __future__ import annotations

import math
import warnings

import pytest
import torch
from helpers import policy_of, stationary_batch, tabular_actor
from tensordict import TensorDict

from torchrl_mirror.exact import FiniteMDP, mirror_descent_step
from torchrl_mirror.objectives import (
    IdentityFeatures,
    PolynomialFeatures,
    RandomFourierFeatures,
    REPSDualLoss,
    SurrogateLoss,
    linear_value_network,
)
from torchrl_mirror.optim import MirrorDescent

RIVER_POLICY = torch.tensor([[0.7, 0.3], [0.35, 0.65], [0.35, 0.65], [0.7, 0.3],
                             [0.02, 0.98], [0.02, 0.98]], dtype=torch.float64)


def tv(p: torch.Tensor, q: torch.Tensor) -> float:
    return 0.5 * (p - q).abs().sum(-1).max().item()


def reps_step(mdp, pi, n, *, next_value, epsilon=0.5, seed=0):
    """One sample REPS step (learned η_P) from n stationary samples of π; returns
    (new policy, exact D_S step at the learned step size 1/η_P, diagnostics)."""
    actor = tabular_actor(pi.log())
    value = linear_value_network(IdentityFeatures(mdp.n_states)).double()  # see the recipe
    dual = REPSDualLoss(value, epsilon=epsilon, next_value=next_value)
    md = MirrorDescent(SurrogateLoss(actor), mode="closed_form", dual=dual, fit_steps=400,
                       fit_lr=0.05, dual_iterations=100)
    info = md.step(stationary_batch(mdp, actor, n, seed))
    exact = mirror_descent_step(mdp, pi, 1.0 / info["temperature"].item(), "shannon")
    return policy_of(actor, mdp.n_states), exact, info


@pytest.mark.slow
def test_state_action_mean_reps_step_approaches_the_exact_step_on_river_swim():
    """RiverSwim's stochastic currents: the sampled-s' dual is biased (Jensen), the
    state-action-mean dual converges to the exact step at the learned step size."""
    mdp = FiniteMDP.river_swim(6)
    gaps = []
    for n in (4_096, 262_144):
        new, exact, info = reps_step(mdp, RIVER_POLICY, n, next_value="state_action_mean")
        gaps.append(tv(new, exact))
        assert abs(info["kl"].item() - 0.5) < 1e-6  # the bound holds with equality
    assert gaps[1] < 0.02 and gaps[1] < gaps[0] / 2
    assert tv(RIVER_POLICY, exact) > 0.1  # the step moves the policy


@pytest.mark.slow
def test_sampled_next_value_is_biased_under_stochastic_transitions():
    """The documented Jensen bias: with one sampled s' per sample the large-batch REPS step
    stays far from the exact one on RiverSwim (state 3's right swim is undervalued).

    Sized to what it proves: at 16,384 samples the TV is 0.19-0.23 over seeds 0-3 (0.19-0.21
    at 32,768), a seed-to-seed spread of 0.02 against a margin of 0.09 over the bound."""
    mdp = FiniteMDP.river_swim(6)
    new, exact, _ = reps_step(mdp, RIVER_POLICY, 16_384, next_value="sample")
    assert tv(new, exact) > 0.1


def test_state_action_mean_equals_the_group_average_of_the_target():
    value = linear_value_network(IdentityFeatures(3))
    with torch.no_grad():
        value.module[1].weight.copy_(torch.tensor([[0.0, 1.0, 5.0]]))
    obs = torch.eye(3)[torch.tensor([0, 0, 0, 1])]
    nxt = torch.eye(3)[torch.tensor([1, 2, 2, 0])]
    batch = TensorDict({"observation": obs, "action": torch.tensor([0, 0, 1, 0]),
                        "next": {"observation": nxt, "reward": torch.ones(4, 1)}}, [4])
    sampled = REPSDualLoss(value).bellman_error(batch)
    grouped = REPSDualLoss(value, next_value="state_action_mean").bellman_error(batch)
    assert torch.allclose(sampled, torch.tensor([2.0, 6.0, 6.0, 0.0]))
    assert torch.allclose(grouped, torch.tensor([4.0, 4.0, 6.0, 0.0]))  # (2 + 6) / 2


def test_returns_form_is_return_minus_baseline():
    value = linear_value_network(PolynomialFeatures(2))
    with torch.no_grad():
        value.module[1].weight.fill_(1.0)
    batch = TensorDict({"observation": torch.tensor([[1.0, 2.0]]),
                        "return_to_go": torch.tensor([[10.0]])}, [1])
    loss = REPSDualLoss(value, form="returns")
    assert loss.bellman_error(batch).item() == pytest.approx(10.0 - (1 + 2 + 1 + 4 + 1))
    with pytest.raises(KeyError, match="return_to_go"):
        loss.bellman_error(batch.exclude("return_to_go"))


def _hostile_step(reward_scale: float, epsilon: float, n: int = 512, outlier: float = 0.0):
    torch.manual_seed(0)
    mdp = FiniteMDP.garnet(5, 3, branching=2, seed=1)
    actor = tabular_actor(torch.zeros(5, 3, dtype=torch.float64))
    batch = stationary_batch(mdp, actor, n, 0)
    batch["next", "reward"] = batch["next", "reward"] * reward_scale
    batch["next", "reward"][0] += outlier
    dual = REPSDualLoss(linear_value_network(IdentityFeatures(5)), epsilon=epsilon)
    md = MirrorDescent(SurrogateLoss(actor), mode="closed_form", dual=dual)
    return md.step(batch), actor, dual


def test_rewards_scaled_by_1e6_give_finite_weights_within_the_bound():
    info, actor, dual = _hostile_step(1e6, 0.5)
    assert all(torch.isfinite(p).all() for p in actor.parameters())
    assert math.isfinite(dual.temperature.item()) and dual.temperature.item() > 1e3
    assert 0 < info["kl"].item() <= 0.5 * 1.1 and math.isfinite(info["dual"].item())


def test_a_dominant_sample_warns_with_the_effective_sample_size_and_stays_finite():
    """One reward of 1e3 among rewards in [0, 1]: it takes most of the weight."""
    with pytest.warns(RuntimeWarning, match=r"effective sample size .* of 512 samples"):
        info, actor, dual = _hostile_step(1.0, epsilon=3.0, outlier=1e3)
    assert all(torch.isfinite(p).all() for p in actor.parameters())
    assert info["ess"].item() < 0.01 and abs(info["kl"].item() - 3.0) < 1e-6


def test_a_well_posed_step_does_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        info, _, _ = _hostile_step(1.0, epsilon=0.2)
    assert abs(info["kl"].item() - 0.2) < 1e-6


def _advantage_step(epsilon: float = 0.3, n: int = 8192):
    """One advantage-form step on a tabular policy: Â random, the dual in η_P alone."""
    mdp = FiniteMDP.garnet(5, 3, branching=2, seed=1)
    actor = tabular_actor(torch.zeros(5, 3, dtype=torch.float64))
    batch = stationary_batch(mdp, actor, n, 0)
    g = torch.Generator().manual_seed(3)
    batch["advantage"] = torch.randn(n, 1, generator=g)
    dual = REPSDualLoss(None, epsilon=epsilon, form="advantage")
    md = MirrorDescent(SurrogateLoss(actor), mode="closed_form", dual=dual, fit_steps=400,
                       fit_lr=0.05)
    return md.step(batch), batch, actor, dual


def test_advantage_form_weights_are_the_softmax_of_the_advantage_at_kl_epsilon():
    info, batch, actor, dual = _advantage_step()
    eta = dual.temperature.item()
    expected = torch.softmax(batch["advantage"].reshape(-1).double() / eta, 0)
    weights = dual.weights(batch)
    assert torch.allclose(weights, expected, rtol=0, atol=1e-12)
    kl = (weights * (weights * weights.numel()).log()).sum().item()  # KL(w ‖ uniform)
    assert abs(kl - 0.3) < 1e-6 and abs(info["kl"].item() - 0.3) < 1e-6
    # the tabular fit is the weighted conditional Σ_{i: s_i=s, a_i=a} w_i / Σ_{i: s_i=s} w_i
    state = batch["observation"].argmax(-1)
    action = batch["action"].argmax(-1) if batch["action"].ndim > 1 else batch["action"]
    target = torch.zeros(5, 3, dtype=torch.float64).index_put_(
        (state, action), weights, accumulate=True)
    target = target / target.sum(-1, keepdim=True)
    assert tv(policy_of(actor, 5), target) < 1e-3


def test_advantage_form_takes_no_value_network_and_needs_the_advantage():
    value = linear_value_network(IdentityFeatures(5))
    with pytest.raises(ValueError, match="form='advantage' takes value_network=None"):
        REPSDualLoss(value, form="advantage")
    with pytest.raises(ValueError, match="form='bellman' needs a value network"):
        REPSDualLoss(None)
    loss = REPSDualLoss(None, form="advantage")
    assert loss.in_keys == ["advantage"]
    with pytest.raises(KeyError, match="no 'advantage'"):
        loss.bellman_error(TensorDict({"observation": torch.zeros(2, 5)}, [2]))
    with pytest.raises(ValueError, match="non-finite advantages"):
        loss.bellman_error(TensorDict({"advantage": torch.tensor([0.0, float("nan")])}, [2]))


def _fourier_batch(n: int = 256, seed: int = 0) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    return TensorDict({
        "observation": torch.randn(n, 3, generator=g),
        "action": torch.randint(0, 2, (n,), generator=g),
        "next": {"observation": torch.randn(n, 3, generator=g),
                 "reward": torch.randn(n, 1, generator=g),
                 "terminated": torch.rand(n, 1, generator=g) < 0.05},
    }, [n])


def _fourier_dual(seed: int = 0) -> REPSDualLoss:
    torch.manual_seed(seed)
    value = linear_value_network(RandomFourierFeatures(3, 32, seed=seed)).double()
    with torch.no_grad():
        value.module[1].weight.normal_()
    return REPSDualLoss(value, epsilon=0.3)


def test_cached_value_features_give_the_same_dual_and_gradient():
    dual, batch = _fourier_dual(), _fourier_batch()
    cached = batch.clone(False)
    assert dual.cache_value_features(cached)
    grads = []
    for td in (batch, cached):
        dual.zero_grad()
        value = dual(td)["loss_reps_dual"]
        value.backward()
        grads.append((value.detach(), *[p.grad.clone() for p in dual.parameters()]))
    for plain, fast in zip(*grads, strict=True):
        torch.testing.assert_close(fast, plain, rtol=0, atol=1e-12)


def test_the_reps_step_with_cached_features_equals_the_plain_step(monkeypatch):
    """MirrorDescent(closed_form) caches φ(s), φ(s') per batch: the same policy, V and η_P
    as evaluating φ at every L-BFGS call, and the caller's batch is left as it was."""
    results = []
    for cache in (False, True):
        if not cache:
            monkeypatch.setattr(REPSDualLoss, "cache_value_features", lambda self, td: False)
        else:
            monkeypatch.undo()
        actor = tabular_actor(torch.zeros(3, 2))  # a linear softmax policy on the 3 inputs
        dual = _fourier_dual()
        md = MirrorDescent(SurrogateLoss(actor), mode="closed_form", dual=dual, fit_steps=20)
        batch = _fourier_batch()
        keys = set(batch.keys(True))
        info = md.step(batch)
        assert set(batch.keys(True)) == keys
        results.append([info["dual"], dual.temperature.detach(),
                        *[p.detach().clone() for p in dual.value_network.parameters()],
                        *[p.detach().clone() for p in actor.parameters()]])
    for plain, fast in zip(*results, strict=True):
        torch.testing.assert_close(fast, plain, rtol=0, atol=1e-10)


def test_a_value_network_with_trainable_features_is_not_cached():
    from tensordict.nn import TensorDictModule

    mlp = TensorDictModule(torch.nn.Sequential(torch.nn.Linear(3, 8), torch.nn.Linear(8, 1)),
                           ["observation"], ["state_value"])
    batch = _fourier_batch()
    assert not REPSDualLoss(mlp).cache_value_features(batch)
    assert "value_features" not in batch.keys(True)


def test_a_batch_without_next_observations_gets_no_half_written_cache():
    batch = _fourier_batch()
    del batch["next", "observation"]
    assert not _fourier_dual().cache_value_features(batch)
    assert "value_features" not in batch.keys(True)
