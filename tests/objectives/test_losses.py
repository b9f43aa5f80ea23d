"""Gradients, numerical robustness, TorchRL integration and error messages of the losses."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from helpers import policy_of, random_logits, stationary_batch, tabular_actor
from hypothesis import given, settings
from hypothesis import strategies as st
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import distributions as D
from torchrl.collectors import Collector
from torchrl.data import Bounded, Categorical
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import (
    IndependentNormal,
    MaskedCategorical,
    ProbabilisticActor,
    TanhNormal,
    ValueOperator,
)
from torchrl.objectives import ClipPPOLoss
from torchrl.trainers import Trainer

from torchrl_mirror.envs import FiniteMDPEnv
from torchrl_mirror.exact import FiniteMDP
from torchrl_mirror.objectives import (
    ConditionalDivergenceLoss,
    ConditionalEntropyLoss,
    CriticLoss,
    REPSDualLoss,
    ShannonEntropyLoss,
    SurrogateLoss,
)
from torchrl_mirror.objectives.functional import entropy, kl_divergence, reps_dual

# ----------------------------------------------------------------- small networks


def mlp_categorical_actor(dtype=torch.float64, obs_dim=3, n_actions=4):
    torch.manual_seed(0)
    net = torch.nn.Sequential(
        torch.nn.Linear(obs_dim, 5), torch.nn.Tanh(), torch.nn.Linear(5, n_actions)
    ).to(dtype)
    return ProbabilisticActor(
        TensorDictModule(net, ["observation"], ["logits"]),
        in_keys=["logits"],
        distribution_class=D.Categorical,
        return_log_prob=True,
    )


def gaussian_actor(distribution_class, dtype=torch.float64, obs_dim=3, act_dim=2):
    torch.manual_seed(0)
    net = torch.nn.Sequential(
        torch.nn.Linear(obs_dim, 5), torch.nn.Tanh(), torch.nn.Linear(5, 2 * act_dim),
        NormalParamExtractor(),
    ).to(dtype)
    return ProbabilisticActor(
        TensorDictModule(net, ["observation"], ["loc", "scale"]),
        in_keys=["loc", "scale"],
        distribution_class=distribution_class,
        return_log_prob=True,
    )


def behaviour_batch(actor, n=32, seed=1, dtype=torch.float64, obs_dim=3):
    """A batch collected by a perturbed copy of ``actor``: observations, the behaviour's
    distribution parameters, sampled actions, their log-probabilities and advantages."""
    g = torch.Generator().manual_seed(seed)
    batch = TensorDict({"observation": torch.randn(n, obs_dim, generator=g, dtype=dtype)}, [n])
    saved = {k: v.clone() for k, v in actor.state_dict().items()}
    with torch.no_grad():
        actor.load_state_dict({k: v + 0.3 * torch.randn_like(v) for k, v in saved.items()})
        torch.manual_seed(seed)
        with set_exploration_type(ExplorationType.RANDOM):
            batch = actor(batch)
        actor.load_state_dict(saved)
    batch["advantage"] = torch.randn(n, 1, generator=g, dtype=dtype)
    return batch


def finite_difference_check(loss, key, batch, eps=1e-6):
    params = [p for p in loss.parameters() if p.requires_grad]
    value = loss(batch)[key]
    grads = torch.autograd.grad(value, params)
    for p, g in zip(params, grads, strict=True):
        flat = p.data.view(-1)
        for i in range(0, flat.numel(), max(1, flat.numel() // 7)):
            old = flat[i].item()
            flat[i] = old + eps
            up = loss(batch)[key].item()
            flat[i] = old - eps
            down = loss(batch)[key].item()
            flat[i] = old
            numeric = (up - down) / (2 * eps)
            assert abs(numeric - g.view(-1)[i].item()) < 1e-6 * max(1.0, abs(numeric))


# ----------------------------------------------------------------- gradients


@pytest.mark.parametrize(
    "make_loss,key",
    [
        (lambda a: ConditionalEntropyLoss(a, coeff=0.5), "loss_conditional_entropy"),
        (lambda a: ConditionalDivergenceLoss(a, direction="forward"),
         "loss_conditional_divergence"),
        (lambda a: ConditionalDivergenceLoss(a, direction="reverse"),
         "loss_conditional_divergence"),
        (lambda a: SurrogateLoss(a), "loss_surrogate"),
    ],
    ids=["entropy", "kl-forward", "kl-reverse", "surrogate"],
)
@pytest.mark.parametrize("actor_kind", ["categorical", "normal", "independent_normal"])
def test_gradients_equal_finite_differences(make_loss, key, actor_kind):
    if actor_kind == "categorical":
        actor = mlp_categorical_actor()
    else:
        cls = D.Normal if actor_kind == "normal" else IndependentNormal
        actor = gaussian_actor(cls)
    batch = behaviour_batch(actor)
    finite_difference_check(make_loss(actor), key, batch)


def test_reps_dual_gradient_equals_finite_differences():
    torch.manual_seed(0)
    value = TensorDictModule(torch.nn.Linear(3, 1).double(), ["observation"], ["state_value"])
    loss = REPSDualLoss(value, epsilon=0.3, initial_temperature=0.7).double()
    g = torch.Generator().manual_seed(2)
    batch = TensorDict(
        {
            "observation": torch.randn(40, 3, generator=g, dtype=torch.float64),
            "next": {
                "observation": torch.randn(40, 3, generator=g, dtype=torch.float64),
                "reward": torch.randn(40, 1, generator=g, dtype=torch.float64),
            },
        },
        [40],
    )
    finite_difference_check(loss, "loss_reps_dual", batch)
    # ∂ĝ/∂η_P = ε + log mean w − Σ w δ/(η_P Σ w) (THEORY.md), against autograd
    delta = loss.bellman_error(batch).detach()
    t = loss.temperature.detach()
    w = torch.softmax(delta / t, 0)
    analytic = loss.epsilon + torch.logsumexp(delta / t, 0) - math.log(40) - (
        w * delta
    ).sum() / t
    (auto,) = torch.autograd.grad(loss(batch)["loss_reps_dual"], loss.log_temperature)
    assert abs(auto.item() / t.item() - analytic.item()) < 1e-10


# ----------------------------------------------------------------- robustness

logit_rows = st.lists(
    st.floats(-1e4, 1e4, allow_nan=False, width=32), min_size=2, max_size=6
)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_entropy_and_kl_are_finite_and_nonnegative_for_extreme_logits(data):
    p_row = data.draw(logit_rows)
    n = len(p_row)
    q_row = data.draw(st.lists(st.floats(-1e4, 1e4, width=32), min_size=n, max_size=n))
    mask = data.draw(st.lists(st.booleans(), min_size=n, max_size=n))
    mask[data.draw(st.integers(0, n - 1))] = True
    p_logits, q_logits = torch.tensor([p_row]), torch.tensor([q_row])
    for p, q in [
        (D.Categorical(logits=p_logits), D.Categorical(logits=q_logits)),
        (D.OneHotCategorical(logits=p_logits), D.OneHotCategorical(logits=q_logits)),
        (
            MaskedCategorical(logits=p_logits, mask=torch.tensor([mask])),
            MaskedCategorical(logits=q_logits, mask=torch.tensor([mask])),
        ),
    ]:
        kl, h = kl_divergence(p, q), entropy(p)
        assert torch.isfinite(kl).all() and (kl >= 0).all()
        assert torch.isfinite(h).all() and (h >= -1e-6).all()
    assert kl_divergence(D.Categorical(logits=p_logits), D.Categorical(logits=p_logits)) < 1e-5


@pytest.mark.parametrize("direction", ["forward", "reverse"])
def test_a_policy_with_a_nan_weight_reports_nan_not_zero(direction):
    # a masked action (π = 0 exactly) counts 0 in the entropy and the KL; a NaN
    # probability is not a masked action, and must not read as a KL or entropy of 0
    actor = mlp_categorical_actor()
    batch = behaviour_batch(actor)
    with torch.no_grad():
        next(actor.parameters())[0, 0] = float("nan")
    divergence = ConditionalDivergenceLoss(actor, direction=direction)(batch)
    entropy_loss = ConditionalEntropyLoss(actor, reduction="none")(batch)
    assert divergence["conditional_divergence"].isnan()
    assert entropy_loss["policy_entropy"].isnan().all()
    logits = torch.tensor([[0.0, float("nan"), 1.0], [0.0, float("-inf"), 1.0]])
    h = entropy(D.Categorical(logits=logits))
    assert h[0].isnan() and torch.isfinite(h[1])  # the NaN row, then a masked action
    kl = kl_divergence(D.Categorical(logits=logits), D.Categorical(logits=logits.flip(0)))
    assert kl.isnan().all()  # each row meets the NaN row on one side


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-1e3, 1e3), st.floats(1e-3, 1e3), st.floats(-1e3, 1e3), st.floats(1e-3, 1e3)
)
def test_gaussian_kl_is_finite_and_nonnegative(loc_p, scale_p, loc_q, scale_q):
    p = D.Normal(torch.tensor([loc_p]), torch.tensor([scale_p]))
    q = D.Normal(torch.tensor([loc_q]), torch.tensor([scale_q]))
    kl = kl_divergence(p, q)
    assert torch.isfinite(kl).all() and (kl >= 0).all()


def test_tanh_normal_uses_monte_carlo_with_samples_setting():
    actor = gaussian_actor(TanhNormal)
    batch = behaviour_batch(actor)
    few = ConditionalDivergenceLoss(actor, samples=1)(batch)["conditional_divergence"]
    many = ConditionalDivergenceLoss(actor, samples=4000)(batch)["conditional_divergence"]
    exact_gauss = ConditionalDivergenceLoss(gaussian_actor(D.Normal), samples=1)
    assert torch.isfinite(few) and torch.isfinite(many)
    # tanh is invertible, so KL(TanhNormal‖TanhNormal) = KL of the underlying Normals
    reference = exact_gauss(batch)["conditional_divergence"]
    assert abs(many - reference) < 0.05 * reference + 1e-3
    h = ConditionalEntropyLoss(actor, samples=64)(batch)["policy_entropy"]
    assert torch.isfinite(h)


def test_reps_dual_is_finite_for_huge_rewards_and_one_dominant_sample():
    delta = torch.zeros(1000, dtype=torch.float64)
    delta[0] = 1e6  # one sample dominates; rewards scaled by 1e6
    value, extras = reps_dual(delta * 1e6, torch.tensor(1.0, dtype=torch.float64), 0.5)
    assert torch.isfinite(value) and torch.isfinite(extras.weights).all()
    assert extras.weights[0] == pytest.approx(1.0)
    assert extras.ess.item() == pytest.approx(1 / 1000)
    assert extras.kl.item() == pytest.approx(torch.log(torch.tensor(1000.0)).item())


# ----------------------------------------------------------------- TorchRL integration


def _finite_env_and_actor():
    mdp = FiniteMDP.garnet(6, 3, branching=2, seed=0)
    env = FiniteMDPEnv(mdp, batch_size=[8], seed=0)
    actor = tabular_actor(random_logits(mdp, 0))
    critic = ValueOperator(torch.nn.Linear(6, 1), in_keys=["observation"])
    return mdp, env, actor, critic


def _total_loss(loss, batch) -> float:
    with torch.no_grad():
        out = loss(batch.clone())
    return sum(v.item() for k, v in out.items() if k.startswith("loss_"))


def _exact_mean_entropy(actor, mdp) -> float:
    pi = policy_of(actor, mdp.n_states)
    return -(pi * pi.log()).sum(-1).mean().item()


@pytest.mark.parametrize(
    "name", ["entropy", "divergence", "shannon", "surrogate", "critic", "reps"]
)
def test_each_loss_trains_inside_torchrl_trainer(name):
    """Eight SGD steps of the Trainer lower the loss on a held-out batch from the starting
    policy, and move what the loss is for: the exact ρ (surrogate), the exact policy
    entropy (R_C). D_C at the behaviour is at its minimum and leaves the policy alone."""
    mdp, env, actor, critic = _finite_env_and_actor()
    loss = {
        "entropy": lambda: ConditionalEntropyLoss(actor, coeff=0.1),
        "divergence": lambda: ConditionalDivergenceLoss(actor),
        "shannon": lambda: ShannonEntropyLoss(actor, n_states=6),
        "surrogate": lambda: SurrogateLoss(actor, critic),
        "critic": lambda: CriticLoss(critic),
        "reps": lambda: REPSDualLoss(critic, epsilon=0.5),
    }[name]()
    held_out = stationary_batch(mdp, actor, 512, seed=99)
    if name in ("surrogate", "critic"):
        loss.make_value_estimator(gamma=0.9, lmbda=0.95)
        with torch.no_grad():  # advantages and targets of the starting critic, kept fixed
            loss.value_estimator(held_out)
    before = [p.detach().clone() for p in loss.parameters()]
    loss_before, rho_before = _total_loss(loss, held_out), mdp.evaluate(policy_of(actor, 6)).rho
    entropy_before = _exact_mean_entropy(actor, mdp)
    collector = Collector(
        env, actor, frames_per_batch=64, total_frames=256, auto_register_policy_transforms=False
    )
    trainer = Trainer(
        collector=collector,
        total_frames=256,
        frame_skip=1,
        optim_steps_per_batch=2,
        loss_module=loss,
        optimizer=torch.optim.SGD(loss.parameters(), lr=0.5),
        progress_bar=False,
    )
    trainer.train()
    change = max((a - b).abs().max().item() for a, b in zip(before, loss.parameters(),
                                                              strict=True))
    if name == "divergence":
        assert change < 1e-5
        return
    assert _total_loss(loss, held_out) < loss_before
    if name == "surrogate":
        assert mdp.evaluate(policy_of(actor, 6)).rho > rho_before
    if name == "entropy":
        assert _exact_mean_entropy(actor, mdp) > entropy_before


def test_divergence_penalty_sums_with_clip_ppo_without_key_clashes():
    mdp, env, actor, critic = _finite_env_and_actor()
    ppo = ClipPPOLoss(actor, critic)
    ppo.make_value_estimator(gamma=0.9, lmbda=0.95)
    penalty = ConditionalDivergenceLoss(actor, direction="reverse", coeff=2.0)
    collector = Collector(
        env, actor, frames_per_batch=64, total_frames=64, auto_register_policy_transforms=False
    )
    batch = next(iter(collector))
    out_ppo, out_pen = ppo(batch), penalty(batch)
    assert not set(out_ppo.keys()) & set(out_pen.keys())
    assert set(out_pen.keys()) == set(penalty.out_keys)
    total = sum(v for k, v in {**out_ppo.to_dict(), **out_pen.to_dict()}.items()
                if k.startswith("loss_"))
    total.backward()
    assert actor.module[0].module.weight.grad is not None


def test_out_keys_match_forward_outputs():
    mdp, env, actor, critic = _finite_env_and_actor()
    batch = stationary_batch(mdp, actor, 32, 0)
    batch["advantage"] = torch.zeros(32, 1)
    batch["value_target"] = torch.zeros(32, 1)
    for loss in [
        ConditionalEntropyLoss(actor), ConditionalDivergenceLoss(actor),
        ShannonEntropyLoss(actor, 6), SurrogateLoss(actor), CriticLoss(critic),
        REPSDualLoss(critic),
    ]:
        assert sorted(loss(batch).keys()) == sorted(loss.out_keys), type(loss).__name__


# ----------------------------------------------------------------- errors


def test_missing_stored_distribution_parameters_are_named():
    actor = mlp_categorical_actor()
    batch = behaviour_batch(actor).exclude("logits")
    with pytest.raises(KeyError, match="stored distribution parameter 'logits'"):
        ConditionalDivergenceLoss(actor)(batch)


def test_wrong_keys_are_named():
    mdp, env, actor, critic = _finite_env_and_actor()
    batch = stationary_batch(mdp, actor, 16, 0)
    loss = ShannonEntropyLoss(actor, n_states=6)
    loss.set_keys(state="cell")
    with pytest.raises(KeyError, match="'cell'"):
        loss(batch)
    surrogate = SurrogateLoss(actor)
    surrogate.set_keys(sample_log_prob="old_log_prob")
    batch["advantage"] = torch.zeros(16, 1)
    with pytest.raises(KeyError, match="'old_log_prob'"):
        surrogate(batch)
    with pytest.raises(KeyError, match="no 'advantage' and no critic_network"):
        SurrogateLoss(actor)(batch.exclude("advantage"))
    with pytest.raises(KeyError, match="actor input 'observation'"):
        ConditionalEntropyLoss(actor)(batch.exclude("observation"))


@pytest.mark.parametrize("make", [ConditionalDivergenceLoss, ConditionalEntropyLoss,
                                  SurrogateLoss, ShannonEntropyLoss])
def test_an_actor_without_a_distribution_is_refused_when_the_loss_is_built(make):
    plain = TensorDictModule(torch.nn.Linear(3, 4), ["observation"], ["logits"])
    with pytest.raises(ValueError, match=f"^{make.__name__}: the actor has no "
                                         "ProbabilisticTensorDictModule"):
        make(plain, **_REQUIRED.get(make, {}))


_REQUIRED = {ShannonEntropyLoss: {"n_states": 6}}  # what each loss needs besides the actor


@pytest.mark.parametrize("make,setting", [
    (ConditionalEntropyLoss, "samples"), (ConditionalDivergenceLoss, "samples"),
    (ShannonEntropyLoss, "samples"), (ShannonEntropyLoss, "n_states"),
])
def test_count_settings_are_whole_numbers_not_truncated(make, setting):
    actor = mlp_categorical_actor()
    base = _REQUIRED.get(make, {})
    with pytest.raises(ValueError, match=f"^{setting} must be an integer ≥ 1, got 2.5$"):
        make(actor, **base | {setting: 2.5})
    assert getattr(make(actor, **base | {setting: np.int64(3)}), setting) == 3


def test_wrong_shapes_and_value_keys_are_named():
    mdp, env, actor, critic = _finite_env_and_actor()
    batch = stationary_batch(mdp, actor, 16, 0)
    batch["advantage"] = torch.zeros(16, 2)
    with pytest.raises(ValueError, match=r"^SurrogateLoss: 'advantage' has shape \(16, 2\), "
                                         r"expected one value per example: \(16,\) or "
                                         r"\(16, 1\)$"):
        SurrogateLoss(actor)(batch)
    batch["advantage"] = torch.zeros(16, 1)
    batch["value_target"] = torch.zeros(16)
    with pytest.raises(ValueError, match=r"^CriticLoss: 'value_target' has shape \(16,\) and "
                                         r"the critic's 'state_value' \(16, 1\)"):
        CriticLoss(critic)(batch)
    batch["value_target"] = torch.zeros(16, 1)
    for loss in (CriticLoss(critic), REPSDualLoss(critic)):
        loss.set_keys(value="v")  # the critic still writes "state_value"
        with pytest.raises(KeyError, match=r"wrote no 'v' \(it writes \['state_value'\]\)"):
            loss(batch)


@pytest.mark.parametrize("hyperparams,message", [
    ({"gamma": 1.5}, "gamma must be in (0, 1], got 1.5"),
    ({"gamma": float("nan")}, "gamma must be in (0, 1], got nan"),
    ({"lmbda": -1}, "lmbda must be in [0, 1], got -1"),
])
def test_value_estimator_hyperparameters_out_of_range_are_refused(hyperparams, message):
    _, _, actor, critic = _finite_env_and_actor()
    for loss in (SurrogateLoss(actor, critic), CriticLoss(critic)):
        with pytest.raises(ValueError) as err:
            loss.make_value_estimator(**hyperparams)
        assert str(err.value) == f"{type(loss).__name__}.make_value_estimator: {message}"


def test_actor_and_action_spec_mismatch_is_rejected():
    continuous = gaussian_actor(D.Normal)
    with pytest.raises(ValueError, match="Normal is continuous but the action spec is discrete"):
        ConditionalDivergenceLoss(continuous, action_spec=Categorical(4))
    with pytest.raises(ValueError, match="discrete but the action spec is continuous"):
        SurrogateLoss(mlp_categorical_actor(), action_spec=Bounded(-1, 1, shape=(2,)))


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_coefficients_are_rejected(bad):
    actor = mlp_categorical_actor()
    value = TensorDictModule(torch.nn.Linear(3, 1), ["observation"], ["state_value"])
    with pytest.raises(ValueError, match="coeff must be a positive"):
        ConditionalEntropyLoss(actor, coeff=bad)
    with pytest.raises(ValueError, match="coeff must be a positive"):
        ConditionalDivergenceLoss(actor, coeff=bad)
    with pytest.raises(ValueError, match="epsilon must be a positive"):
        REPSDualLoss(value, epsilon=bad)
    with pytest.raises(ValueError, match="direction must be one of"):
        ConditionalDivergenceLoss(actor, direction="backward")
    with pytest.raises(ValueError, match="reduction must be one of"):
        ConditionalEntropyLoss(actor, reduction="max")


def test_coefficients_are_schedulable_buffers():
    loss = ConditionalDivergenceLoss(mlp_categorical_actor(), coeff=1.0)
    batch = behaviour_batch(mlp_categorical_actor())
    a = loss(batch)["loss_conditional_divergence"]
    loss.coeff.fill_(3.0)
    assert torch.allclose(loss(batch)["loss_conditional_divergence"], 3 * a)
    assert "coeff" in dict(loss.named_buffers())


# ----------------------------------------------------------------- TorchRL key contracts


LOSSES = {
    "entropy": lambda actor, critic: ConditionalEntropyLoss(actor, coeff=0.1),
    "divergence": lambda actor, critic: ConditionalDivergenceLoss(actor),
    "shannon": lambda actor, critic: ShannonEntropyLoss(actor, n_states=6),
    "surrogate": lambda actor, critic: SurrogateLoss(actor, critic),
    "surrogate_no_critic": lambda actor, critic: SurrogateLoss(actor),
    "critic": lambda actor, critic: CriticLoss(critic),
    "reps": lambda actor, critic: REPSDualLoss(critic, epsilon=0.5),
}


def _collected(actor, env, with_advantage: bool):
    collector = Collector(env, actor, frames_per_batch=64, total_frames=64,
                          auto_register_policy_transforms=False)
    batch = next(iter(collector))
    collector.shutdown()
    if with_advantage:
        batch["advantage"] = torch.randn(batch.shape + (1,))
    return batch


def _loss_and_collected_batch(name: str):
    """The loss ``name`` of LOSSES (with GAE where it estimates) and a collected batch."""
    mdp, env, actor, critic = _finite_env_and_actor()
    loss = LOSSES[name](actor, critic)
    if name in ("surrogate", "critic"):
        loss.make_value_estimator(gamma=0.9, lmbda=0.95)
    return loss, _collected(actor, env, with_advantage=name == "surrogate_no_critic")


@pytest.mark.parametrize("name", list(LOSSES))
def test_selecting_the_in_keys_of_a_collected_batch_gives_the_same_outputs(name):
    loss, batch = _loss_and_collected_batch(name)
    selected = batch.select(*loss.in_keys)  # strict: every declared key is in the batch
    full, only = loss(batch.clone()), loss(selected)
    assert set(only.keys()) == set(loss.out_keys)
    for key in loss.out_keys:
        torch.testing.assert_close(only[key], full[key], rtol=0, atol=0)


@pytest.mark.parametrize("name", list(LOSSES))
def test_select_out_keys_keeps_only_the_chosen_outputs(name):
    loss, batch = _loss_and_collected_batch(name)
    every = list(loss.out_keys)
    first_loss = next(k for k in every if k.startswith("loss_"))
    loss.select_out_keys(first_loss)
    assert loss.out_keys == [first_loss] and list(loss(batch.clone()).keys()) == [first_loss]
    loss.reset_out_keys()
    assert loss.out_keys == every and sorted(loss(batch.clone()).keys()) == sorted(every)
    loss.out_keys = every[-1:]  # settable, as TorchRL's losses
    assert loss.out_keys == every[-1:]


def test_the_divergence_declares_the_behaviour_policys_distribution_parameters():
    for distribution, params in [(D.Normal, ["loc", "scale"]), (TanhNormal, ["loc", "scale"])]:
        loss = ConditionalDivergenceLoss(gaussian_actor(distribution))
        assert loss.in_keys == ["observation", *params]
    assert ConditionalDivergenceLoss(mlp_categorical_actor()).in_keys == ["observation",
                                                                           "logits"]


def test_the_surrogates_critic_is_a_registered_submodule():
    mdp, env, actor, critic = _finite_env_and_actor()
    batch = _collected(actor, env, with_advantage=False).apply(
        lambda t: t.double() if t.is_floating_point() else t)
    loss = SurrogateLoss(actor, critic)
    assert any(k.startswith("critic_network.") for k in loss.state_dict())
    assert {id(p) for p in critic.parameters()} <= {id(p) for p in loss.parameters()}
    loss.to(torch.float64)
    assert all(p.dtype == torch.float64 for p in critic.parameters())
    # the surrogate's gradient never reaches the critic (V is read under no_grad)
    loss.make_value_estimator(gamma=0.9, lmbda=0.95)
    loss(batch)["loss_surrogate"].backward()
    assert all(p.grad is None for p in critic.parameters())
