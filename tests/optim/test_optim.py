"""MirrorDescent and DualAveraging: linear algebra, trust-region guarantees, convergence to
the exact steps of torchrl_mirror.exact, and exact state_dict round trips."""

from __future__ import annotations

import math

import pytest
import torch
from helpers import policy_of, random_logits, stationary_batch, tabular_actor
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch.func import functional_call
from torch.nn.utils import parameters_to_vector
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import ProbabilisticActor

from torchrl_mirror.exact import (
    FiniteMDP,
    StepSizeSchedule,
    dual_averaging_step,
    linearized_step,
    mirror_descent_step,
)
from torchrl_mirror.objectives import (
    ConditionalDivergenceLoss,
    ConditionalEntropyLoss,
    REPSDualLoss,
    SurrogateLoss,
    linear_value_network,
)
from torchrl_mirror.optim import (
    DualAveraging,
    MirrorDescent,
    TrustRegionSettings,
    conjugate_gradient,
    kl_hessian_vector_product,
)


def tv(p: torch.Tensor, q: torch.Tensor) -> float:
    return 0.5 * (p - q).abs().sum(-1).max().item()


def small_actor(dtype=torch.float32, seed=0):
    torch.manual_seed(seed)
    net = torch.nn.Sequential(torch.nn.Linear(4, 6), torch.nn.Tanh(), torch.nn.Linear(6, 3))
    return ProbabilisticActor(
        TensorDictModule(net.to(dtype), ["observation"], ["logits"]),
        in_keys=["logits"], distribution_class=torch.distributions.Categorical,
        return_log_prob=True,
    )


def random_batch(actor, n=512, seed=0, dtype=torch.float32):
    g = torch.Generator().manual_seed(seed)
    batch = TensorDict({"observation": torch.randn(n, 4, generator=g, dtype=dtype)}, [n])
    torch.manual_seed(seed)
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        batch = actor(batch)
    batch["advantage"] = torch.randn(n, 1, generator=g, dtype=dtype)
    return batch


# ----------------------------------------------------------------- linear algebra


@pytest.mark.parametrize("seed", range(5))
def test_conjugate_gradient_solves_spd_systems(seed):
    g = torch.Generator().manual_seed(seed)
    n = 20 + 5 * seed
    Q, _ = torch.linalg.qr(torch.randn(n, n, generator=g, dtype=torch.float64))
    A = Q @ torch.diag(torch.logspace(0, 2, n, dtype=torch.float64)) @ Q.T
    b = torch.randn(n, generator=g, dtype=torch.float64)
    x, info = conjugate_gradient(lambda v: A @ v, b, iterations=4 * n, residual_tol=1e-26)
    assert (A @ x - b).abs().max() < 1e-10
    assert info.residual < 1e-10


def test_fisher_vector_product_equals_explicit_hessian_of_mean_kl():
    actor = small_actor(torch.float64)
    batch = random_batch(actor, n=64, dtype=torch.float64)
    loss = ConditionalDivergenceLoss(actor, direction="forward")
    params = [p for p in loss.actor_network_params.values(True, True)]
    names = [n for n, _ in actor.named_parameters()]
    theta = parameters_to_vector(params).detach()
    Fv = kl_hessian_vector_product(loss.divergence(batch).mean(), params, damping=0.0)

    def mean_kl(flat):
        chunks, start = {}, 0
        for name, p in zip(names, params, strict=True):
            chunks[name] = flat[start : start + p.numel()].view_as(p)
            start += p.numel()
        logits = functional_call(actor, chunks, (batch.select("observation").copy(),))["logits"]
        old = torch.log_softmax(batch["logits"], -1)
        new = torch.log_softmax(logits, -1)
        return (old.exp() * (old - new)).sum(-1).mean()

    H = torch.autograd.functional.hessian(mean_kl, theta)
    v = torch.randn(theta.numel(), dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    assert (Fv(v) - H @ v).abs().max() < 1e-6
    assert (H @ v).abs().max() > 1e-3


# ----------------------------------------------------------------- trust region


@pytest.mark.parametrize("direction", ["forward", "reverse"])
def test_accepted_trust_region_steps_respect_the_bound_and_improve(direction):
    actor = small_actor()
    md = MirrorDescent(
        SurrogateLoss(actor), ConditionalDivergenceLoss(actor, direction=direction),
        mode="trust_region", max_kl=0.01,
    )
    accepted = 0
    for seed in range(8):
        info = md.step(random_batch(actor, seed=seed))
        if info["accepted"]:
            accepted += 1
            assert info["kl"] <= 0.01 * (1 + 1e-6)
            assert info["actual_improvement"] > 0
            assert info["surrogate_after"] > info["surrogate_before"]
    assert accepted >= 6
    assert md.iteration == 8


def _trust_region_step(batch, fisher_stride: int) -> torch.Tensor:
    actor = small_actor(dtype=torch.float64)
    md = MirrorDescent(SurrogateLoss(actor, normalize_advantage=False),
                       ConditionalDivergenceLoss(actor), mode="trust_region", max_kl=0.01,
                       fisher_stride=fisher_stride)
    before = parameters_to_vector(actor.parameters()).detach().clone()
    md.step(batch)
    return parameters_to_vector(actor.parameters()).detach() - before


def test_a_fisher_on_every_kth_row_is_the_fisher_of_those_rows():
    """fisher_stride=2 on a batch whose rows come in identical pairs sees each pair once,
    so its Fisher (a mean) and hence its step equal the full batch's; on a batch of
    distinct rows the step differs, because the Fisher then is of half the states."""
    half = random_batch(small_actor(dtype=torch.float64), n=128, dtype=torch.float64)
    pairs = torch.stack([half, half], 1).reshape(-1)  # rows 2i and 2i+1 are the same
    full = _trust_region_step(pairs, 1)
    assert full.abs().max() > 1e-4  # a real step
    torch.testing.assert_close(_trust_region_step(pairs, 2), full, rtol=1e-8, atol=1e-10)
    distinct = random_batch(small_actor(dtype=torch.float64), n=256, seed=3,
                            dtype=torch.float64)
    assert (_trust_region_step(distinct, 2) - _trust_region_step(distinct, 1)).abs().max() \
        > 1e-6
    with pytest.raises(ValueError, match="fisher_stride"):
        TrustRegionSettings(fisher_stride=0)


def test_nan_surrogate_leaves_parameters_bit_for_bit_unchanged():
    actor = small_actor()
    md = MirrorDescent(SurrogateLoss(actor), ConditionalDivergenceLoss(actor), max_kl=0.01)
    before = [p.detach().clone() for p in actor.parameters()]
    batch = random_batch(actor)
    batch["advantage"][0] = float("nan")
    info = md.step(batch)
    assert not info["accepted"] and info["status"] == 2  # non_finite_direction
    assert all(torch.equal(a, b) for a, b in zip(before, actor.parameters(), strict=True))


def test_unsatisfiable_trust_region_restores_parameters_exactly():
    actor = small_actor()
    md = MirrorDescent(SurrogateLoss(actor), ConditionalDivergenceLoss(actor), max_kl=1e-30)
    before = [p.detach().clone() for p in actor.parameters()]
    info = md.step(random_batch(actor))
    assert not info["accepted"] and info["status"] == 1  # line_search_failed
    assert info["backtracks"] == md.config.max_backtracks
    assert all(torch.equal(a, b) for a, b in zip(before, actor.parameters(), strict=True))


def test_bad_settings_are_rejected():
    actor = small_actor()
    s, d = SurrogateLoss(actor), ConditionalDivergenceLoss(actor)
    with pytest.raises(ValueError, match="max_kl must be a positive"):
        MirrorDescent(s, d, max_kl=0.0)
    with pytest.raises(TypeError, match="max_kll"):
        MirrorDescent(s, d, max_kll=0.01)
    with pytest.raises(ValueError, match="backtrack_ratio"):
        MirrorDescent(s, d, backtrack_ratio=1.5)
    with pytest.raises(ValueError, match="needs a ConditionalDivergenceLoss"):
        MirrorDescent(s, mode="proximal")
    with pytest.raises(ValueError, match="same actor"):
        MirrorDescent(s, ConditionalDivergenceLoss(small_actor(seed=1)))
    with pytest.raises(ValueError, match="mode must be one of"):
        MirrorDescent(s, d, mode="adam")


# ----------------------------------------------------------------- exact agreement


def exact_advantage_batch(mdp, actor, n, seed, advantage_table):
    batch = stationary_batch(mdp, actor, n, seed)
    batch["advantage_per_action"] = advantage_table[batch["state"]].float()
    return batch


def test_proximal_mode_converges_to_the_exact_linearized_step():
    mdp = FiniteMDP.garnet(6, 3, branching=2, seed=3)
    actor = tabular_actor(random_logits(mdp, 0))
    pi_old = policy_of(actor, 6)
    step_size = 2.0
    target = linearized_step(mdp, pi_old, step_size)
    batch = exact_advantage_batch(mdp, actor, 4000, 0, mdp.evaluate(pi_old).advantage)
    md = MirrorDescent(
        SurrogateLoss(actor),
        ConditionalDivergenceLoss(actor, direction="reverse", coeff=1 / step_size),
        mode="proximal", lr=0.05, epochs=600,
    )
    start = tv(pi_old, target)
    md.step(batch)
    assert tv(policy_of(actor, 6), target) < 1e-3 < start


def _dual_averaging_fix_setup():
    """A Garnet, a tabular actor, η = 2, the exact DA optimum and DualAveraging(fix)."""
    mdp = FiniteMDP.garnet(6, 3, branching=2, seed=3)
    actor = tabular_actor(random_logits(mdp, 0))
    step_size = 2.0
    target = dual_averaging_step(mdp, step_size, "conditional")
    da = DualAveraging(
        SurrogateLoss(actor), ConditionalEntropyLoss(actor), mode="fix",
        schedule=StepSizeSchedule("constant", step_size), inner_steps=300,
        optimizer=torch.optim.Adam(actor.parameters(), lr=0.05),
    )
    return mdp, actor, step_size, target, da


@pytest.mark.slow
def test_dual_averaging_fix_converges_to_the_exact_regularized_optimum():
    mdp, actor, step_size, target, da = _dual_averaging_fix_setup()
    gaps = []
    for k in range(12):
        pi = policy_of(actor, 6)
        # soft advantages: the bias of π under the regularized reward r − log π / η
        soft = FiniteMDP(mdp.P, mdp.r - torch.log(pi) / step_size)
        h = soft.evaluate(pi).bias
        batch = exact_advantage_batch(mdp, actor, 1000, k, mdp.r + mdp.next_value(h))
        da.step(batch)
        gaps.append(tv(policy_of(actor, 6), target))
    assert gaps[-1] < 1e-3 < gaps[0]


@pytest.mark.slow
def test_closed_form_mode_approaches_the_exact_reps_step():
    mdp = FiniteMDP.garnet(6, 3, branching=2, seed=3)
    actor = tabular_actor(random_logits(mdp, 0))
    pi_old = policy_of(actor, 6)
    step_size = 2.0
    target = mirror_descent_step(mdp, pi_old, step_size, "shannon")

    class OneHot(torch.nn.Module):
        out_features = 6

        def forward(self, x):
            return x

    dual = REPSDualLoss(
        linear_value_network(OneHot()), initial_temperature=1 / step_size,
        learn_temperature=False,
    )
    md = MirrorDescent(SurrogateLoss(actor), mode="closed_form", dual=dual, fit_steps=800,
                       fit_lr=0.05)
    # Sized to what it proves: the TV left is the sample step's large-sample bias
    # (docs/losses/reps_dual.md), not noise: 0.012-0.015 over seeds 0-2 at 50,000 samples,
    # 0.010-0.017 at 200,000, against 0.205 for the old policy.
    info = md.step(stationary_batch(mdp, actor, 50_000, 0))
    assert tv(policy_of(actor, 6), target) < 0.02 < tv(pi_old, target)
    assert 0 < info["ess"] <= 1 and info["kl"] > 0


# ----------------------------------------------------------------- state


@pytest.mark.parametrize("mode", ["trust_region", "proximal"])
def test_state_dict_round_trip_reproduces_the_next_step(mode):
    def build():
        actor = small_actor()
        md = MirrorDescent(SurrogateLoss(actor), ConditionalDivergenceLoss(actor), mode=mode,
                           **({"epochs": 3, "minibatch_size": 128, "lr": 1e-2}
                              if mode == "proximal" else {}))
        return actor, md

    actor, md = build()
    md.step(random_batch(actor, seed=0))
    saved_md = md.state_dict()
    saved_actor = {k: v.clone() for k, v in actor.state_dict().items()}
    info_a = md.step(random_batch(actor, seed=1))
    params_a = [p.detach().clone() for p in actor.parameters()]

    actor2, md2 = build()
    actor2.load_state_dict(saved_actor)
    md2.load_state_dict(saved_md)
    info_b = md2.step(random_batch(actor2, seed=1))
    assert all(torch.equal(a, b) for a, b in zip(params_a, actor2.parameters(), strict=True))
    assert all(
        torch.equal(info_a[k], info_b[k]) or (math.isnan(info_a[k]) and math.isnan(info_b[k]))
        for k in info_a.keys()  # noqa: SIM118 (a TensorDict does not iterate keys)
    )
    assert md2.iteration == 2


@pytest.mark.slow
def test_dual_averaging_with_plain_advantages_settles_on_a_biased_point():
    """Neu et al.'s caveat: without the entropy in the value (plain A^π), the same
    iteration does not reach the regularized optimum."""
    mdp, actor, step_size, target, da = _dual_averaging_fix_setup()
    for k in range(12):
        pi = policy_of(actor, 6)
        da.step(exact_advantage_batch(mdp, actor, 1000, k, mdp.evaluate(pi).advantage))
    assert tv(policy_of(actor, 6), target) > 5e-3


class _OneHotFeatures(torch.nn.Module):
    """V(x) = w · onehot(x): the dual's tabular value features."""

    out_features = 6

    def forward(self, x):
        return x


def _finite_update(kind: str):
    """(actor, the update object, the other modules it reads, a batch maker) on a Garnet."""
    mdp = FiniteMDP.garnet(6, 3, branching=2, seed=3)
    actor = tabular_actor(random_logits(mdp, 0))
    surrogate, extra = SurrogateLoss(actor), []
    if kind == "closed_form":
        dual = REPSDualLoss(linear_value_network(_OneHotFeatures()), epsilon=0.5)
        update = MirrorDescent(surrogate, mode="closed_form", dual=dual, fit_steps=20,
                               fit_lr=0.05, dual_iterations=20)
        extra = [dual]
    elif kind == "dual_averaging_a3c":
        update = DualAveraging(surrogate, ConditionalEntropyLoss(actor, coeff=0.01),
                               mode="a3c", lr=0.05)
    else:  # dual_averaging_fix
        update = DualAveraging(surrogate, ConditionalEntropyLoss(actor), mode="fix",
                               schedule=StepSizeSchedule("constant", 2.0), inner_steps=5,
                               optimizer=torch.optim.Adam(actor.parameters(), lr=0.05))

    def batch(seed):
        b = stationary_batch(mdp, actor, 256, seed)
        table = mdp.evaluate(policy_of(actor, 6)).advantage
        b["advantage"] = table[b["state"], b["action"].argmax(-1)].float().unsqueeze(-1)
        b["advantage_per_action"] = table[b["state"]].float()
        return b

    return actor, update, extra, batch


@pytest.mark.parametrize("kind", ["closed_form", "dual_averaging_a3c", "dual_averaging_fix"])
def test_the_other_updates_round_trip_their_state_to_the_same_next_step(kind):
    actor, update, extra, batch = _finite_update(kind)
    start = [p.detach().clone() for p in actor.parameters()]
    update.step(batch(0))
    update.step(batch(1))
    saved = update.state_dict()
    saved_modules = [{k: v.clone() for k, v in m.state_dict().items()} for m in [actor, *extra]]
    update.step(batch(2))
    after = [p.detach().clone() for p in actor.parameters()]
    assert any(not torch.equal(a, b) for a, b in zip(after, start, strict=True))  # it moved

    actor2, update2, extra2, batch2 = _finite_update(kind)
    for module, state in zip([actor2, *extra2], saved_modules, strict=True):
        module.load_state_dict(state)
    update2.load_state_dict(saved)
    assert update2.iteration == 2
    update2.step(batch2(2))
    assert all(torch.equal(a, b) for a, b in zip(after, actor2.parameters(), strict=True))


@pytest.mark.parametrize("settings,message", [
    ({"max_kl": "0.01"}, "max_kl must be a positive finite number, got '0.01'"),
    ({"cg_iterations": 2.5}, "cg_iterations must be an integer ≥ 1, got 2.5"),
    ({"cg_damping": None}, "cg_damping must be a finite number ≥ 0, got None"),
    ({"max_backtracks": True}, "max_backtracks must be an integer ≥ 1, got True"),
])
def test_a_bad_setting_is_refused_at_construction_by_name(settings, message):
    actor = small_actor()
    with pytest.raises(ValueError) as err:
        MirrorDescent(SurrogateLoss(actor), ConditionalDivergenceLoss(actor), **settings)
    assert str(err.value) == message


def test_the_wrong_loss_is_named_and_a_bool_step_refused():
    actor = small_actor()
    with pytest.raises(TypeError, match="divergence must be a ConditionalDivergenceLoss, "
                                        "got ConditionalEntropyLoss"):
        MirrorDescent(SurrogateLoss(actor), ConditionalEntropyLoss(actor))
    with pytest.raises(TypeError, match="entropy must be a ConditionalEntropyLoss"):
        DualAveraging(SurrogateLoss(actor), ConditionalDivergenceLoss(actor))
    da = DualAveraging(SurrogateLoss(actor), ConditionalEntropyLoss(actor))
    with pytest.raises(ValueError, match="step must be an integer ≥ 1, got True"):
        da.step(random_batch(actor), step=True)


def test_proximal_minibatches_read_advantages_estimated_once_on_the_whole_batch():
    from torchrl.collectors import Collector
    from torchrl.modules import ValueOperator

    from torchrl_mirror.envs import FiniteMDPEnv

    mdp = FiniteMDP.garnet(6, 3, branching=2, seed=3)
    actor = tabular_actor(random_logits(mdp, 0))
    critic = ValueOperator(torch.nn.Linear(6, 1), in_keys=["observation"])
    surrogate = SurrogateLoss(actor, critic)
    surrogate.make_value_estimator(gamma=0.9, lmbda=0.95)
    collector = Collector(FiniteMDPEnv(mdp, batch_size=[4], seed=0), actor,
                          frames_per_batch=256, total_frames=256,
                          auto_register_policy_transforms=False)
    batch = next(iter(collector))
    collector.shutdown()
    calls = []
    surrogate.value_estimator.register_forward_hook(lambda *args: calls.append(args[1][0].shape))
    update = MirrorDescent(surrogate, ConditionalDivergenceLoss(actor), mode="proximal",
                           epochs=2, minibatch_size=32)
    update.step(batch)
    assert calls == [batch.shape]  # once, on the [envs, time] trajectories, not per minibatch


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Pendulum-v1"])
def test_proximal_runs_the_actor_once_per_minibatch_and_steps_as_with_two_forwards(
        env_id, monkeypatch):
    """The surrogate and the divergence share one actor forward per minibatch
    (shared_current_dist); the step is the one two separate forwards give."""
    import contextlib

    import torchrl_mirror.optim.proximal as proximal_module
    from torchrl_mirror.envs import make_env
    from torchrl_mirror.models import make_actor

    env = make_env(env_id, num_envs=4, seed=0)
    torch.manual_seed(0)
    actor = make_actor(env.observation_spec["observation"].shape[-1],
                       env.action_spec_unbatched, [16], "tanh")
    with torch.no_grad():  # as a collector gathers it
        batch = env.rollout(32, actor, break_when_any_done=False).reshape(-1)
    batch["advantage"] = torch.randn(batch.shape[0], 1)
    start = {k: v.clone() for k, v in actor.state_dict().items()}
    network = actor.module[0]  # the MLP inside the probabilistic actor
    forwards = []
    network.register_forward_hook(lambda *args: forwards.append(1))

    def step():
        actor.load_state_dict(start)
        update = MirrorDescent(SurrogateLoss(actor), ConditionalDivergenceLoss(actor, coeff=3.0),
                               mode="proximal", lr=1e-2, epochs=2, minibatch_size=32, seed=0)
        forwards.clear()
        update.step(batch)
        return {k: v.clone() for k, v in actor.state_dict().items()}, len(forwards)

    shared, shared_forwards = step()
    monkeypatch.setattr(proximal_module, "shared_current_dist", contextlib.nullcontext)
    separate, separate_forwards = step()
    minibatch_steps = 2 * 4  # 2 epochs of 128 rows in minibatches of 32
    # per minibatch step: one forward shared, or two; plus the step's own evaluations
    assert separate_forwards - shared_forwards == minibatch_steps
    for key in shared:
        torch.testing.assert_close(shared[key], separate[key], rtol=1e-6, atol=1e-7)
    assert any(not torch.equal(shared[k], start[k]) for k in start)


def test_proximal_steps_on_a_batch_gathered_with_gradients_on_as_on_one_without():
    """env.rollout(actor) outside torch.no_grad() stores log-probabilities and
    distribution parameters that carry the actor's graph; the losses read them as data,
    so every minibatch step runs (no "backward through the graph a second time") and
    the step is the one the same batch gives gathered under no_grad."""
    from torchrl_mirror.envs import make_env
    from torchrl_mirror.models import make_actor

    env = make_env("Pendulum-v1", num_envs=4, seed=0)
    torch.manual_seed(0)
    actor = make_actor(3, env.action_spec_unbatched, [16], "tanh")
    start = {k: v.clone() for k, v in actor.state_dict().items()}

    def step(grad: bool):
        actor.load_state_dict(start)
        torch.manual_seed(1)
        with torch.set_grad_enabled(grad):
            batch = env.rollout(32, actor, break_when_any_done=False).reshape(-1)
        assert batch["action_log_prob"].requires_grad == grad
        batch["advantage"] = torch.linspace(-1, 1, batch.shape[0]).unsqueeze(-1)
        MirrorDescent(SurrogateLoss(actor), ConditionalDivergenceLoss(actor, coeff=3.0),
                      mode="proximal", lr=1e-2, epochs=2, minibatch_size=32,
                      seed=0).step(batch)
        return {k: v.clone() for k, v in actor.state_dict().items()}

    env.set_seed(0)
    with_grad = step(True)
    env.set_seed(0)
    without = step(False)
    for key in without:
        torch.testing.assert_close(with_grad[key], without[key])
