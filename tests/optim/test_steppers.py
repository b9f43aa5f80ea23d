"""TRPO inside a torchrl.trainers.Trainer, through MirrorDescentStepper, learns."""

from __future__ import annotations

import pytest
import torch
from helpers import policy_of, tabular_actor
from torchrl.collectors import Collector
from torchrl.modules import ValueOperator
from torchrl.trainers import Trainer

from torchrl_mirror.envs import FiniteMDPEnv
from torchrl_mirror.exact import FiniteMDP
from torchrl_mirror.objectives import (
    ConditionalDivergenceLoss,
    ConditionalEntropyLoss,
    CriticLoss,
    SurrogateLoss,
)
from torchrl_mirror.optim import (
    DualAveraging,
    DualAveragingStepper,
    MirrorDescent,
    MirrorDescentStepper,
)


def _run(make_stepper, frames=40 * 256):
    torch.manual_seed(0)
    mdp = FiniteMDP.garnet(8, 3, branching=2, seed=5)
    env = FiniteMDPEnv(mdp, batch_size=[16], seed=0)
    actor = tabular_actor(torch.zeros(8, 3, dtype=torch.float64))
    critic = ValueOperator(torch.nn.Linear(8, 1), in_keys=["observation"])
    surrogate = SurrogateLoss(actor, critic, normalize_advantage=True)
    surrogate.make_value_estimator(gamma=0.95, lmbda=0.95)
    stepper = make_stepper(actor, critic, surrogate)
    collector = Collector(env, actor, frames_per_batch=256, total_frames=frames,
                          auto_register_policy_transforms=False)
    trainer = Trainer(collector=collector, total_frames=frames, frame_skip=1,
                      optim_steps_per_batch=1, loss_module=surrogate,
                      optimization_stepper=stepper, progress_bar=False)
    rho_before = mdp.evaluate(policy_of(actor, 8)).rho.item()
    trainer.train()
    rho_after = mdp.evaluate(policy_of(actor, 8)).rho.item()
    return mdp, rho_before, rho_after, stepper


def _critic(critic):
    return {"critic_loss": CriticLoss(critic),
            "critic_optimizer": torch.optim.Adam(critic.parameters(), lr=1e-2),
            "critic_steps": 5}


@pytest.mark.parametrize("direction", ["forward", "reverse"])
def test_trpo_in_a_trainer_improves_the_exact_average_reward(direction):
    def make(actor, critic, surrogate):
        md = MirrorDescent(surrogate, ConditionalDivergenceLoss(actor, direction=direction),
                           max_kl=0.02)
        return MirrorDescentStepper(md, **_critic(critic))

    mdp, before, after, stepper = _run(make)
    rho_star = mdp.solve().rho.item()
    assert after - before > 0.5 * (rho_star - before)  # closes over half the gap
    assert stepper.state_dict()["policy"]["iteration"] == 40


def test_a3c_in_a_trainer_improves_the_exact_average_reward():
    def make(actor, critic, surrogate):
        da = DualAveraging(surrogate, ConditionalEntropyLoss(actor, coeff=0.01), mode="a3c",
                           lr=0.05)
        return DualAveragingStepper(da, **_critic(critic))

    mdp, before, after, stepper = _run(make)
    rho_star = mdp.solve().rho.item()
    assert after - before > 0.5 * (rho_star - before)  # closes over half the gap (seed 0: 87%)
    assert stepper.state_dict()["policy"]["iteration"] == 40


def test_critic_arguments_come_together():
    with pytest.raises(ValueError, match="together"):
        MirrorDescentStepper(None, critic_loss=object())


def _stepper_parts(seed=0):
    """A tabular actor, a critic, TRPO's stepper with the user's GAE (γ 0.5, λ 0.9), and a
    Trainer around it, on a Garnet."""
    torch.manual_seed(seed)
    mdp = FiniteMDP.garnet(8, 3, branching=2, seed=5)
    env = FiniteMDPEnv(mdp, batch_size=[16], seed=seed)
    actor = tabular_actor(torch.zeros(8, 3, dtype=torch.float64))
    critic = ValueOperator(torch.nn.Linear(8, 1), in_keys=["observation"])
    surrogate = SurrogateLoss(actor, critic, normalize_advantage=True)
    surrogate.make_value_estimator(gamma=0.5, lmbda=0.9)
    md = MirrorDescent(surrogate, ConditionalDivergenceLoss(actor), max_kl=0.02)
    stepper = MirrorDescentStepper(md, **_critic(critic))
    collector = Collector(env, actor, frames_per_batch=256, total_frames=10 * 256,
                          auto_register_policy_transforms=False)
    trainer = Trainer(collector=collector, total_frames=10 * 256, frame_skip=1,
                      optim_steps_per_batch=1, loss_module=surrogate,
                      optimization_stepper=stepper, progress_bar=False)
    return actor, critic, surrogate, stepper, trainer, collector


def test_the_stepper_estimates_once_per_batch_with_the_users_estimator():
    from torchrl.objectives.value import GAE

    actor, critic, surrogate, stepper, _, collector = _stepper_parts()
    batch = next(iter(collector))
    expected = batch.clone()
    GAE(gamma=0.5, lmbda=0.9, value_network=critic)(expected)  # before the critic moves
    calls = []
    surrogate.value_estimator.register_forward_hook(lambda *args: calls.append(1))
    info = stepper.step(None, batch)
    assert len(calls) == 1  # not once per line-search trial, not again for the critic
    assert torch.equal(batch["value_target"], expected["value_target"])
    assert torch.equal(batch["advantage"], expected["advantage"])
    assert bool(info["accepted"]) and info["loss_critic"] > 0
    collector.shutdown()


def test_a_trainer_checkpoint_restores_policy_critic_and_both_optimizers_bit_for_bit():
    actor, critic, surrogate, stepper, trainer, collector = _stepper_parts()
    for i, batch in enumerate(collector):  # three updates, then a checkpoint
        stepper.step(trainer, batch)
        if i == 2:
            break
    saved = trainer.state_dict()
    batch = next(iter(collector))
    stepper.step(trainer, batch.clone())
    after = [p.detach().clone() for p in [*actor.parameters(), *critic.parameters()]]
    collector.shutdown()

    actor2, critic2, _, stepper2, trainer2, collector2 = _stepper_parts(seed=1)
    assert not all(torch.equal(a, b) for a, b in zip(
        [p for p in actor.parameters()], actor2.parameters(), strict=True))
    trainer2.load_state_dict(saved)
    assert stepper2.mirror_descent.iteration == 3
    stepper2.step(trainer2, batch.clone())
    restored = [*actor2.parameters(), *critic2.parameters()]
    assert all(torch.equal(a, b) for a, b in zip(after, restored, strict=True))
    collector2.shutdown()


def test_loading_a_stepper_keeps_this_runs_settings():
    _, _, surrogate, stepper, trainer, collector = _stepper_parts()
    stepper.step(trainer, next(iter(collector)))
    saved = stepper.state_dict()
    collector.shutdown()
    _, _, surrogate2, stepper2, _, collector2 = _stepper_parts(seed=1)
    surrogate2.make_value_estimator(gamma=0.7, lmbda=0.8)  # this run's γ, λ
    stepper2.critic_loss.coeff.fill_(0.5)
    stepper2.load_state_dict(saved)
    assert surrogate2.value_estimator.gamma.item() == pytest.approx(0.7)
    assert stepper2.critic_loss.coeff.item() == 0.5
    assert stepper2.mirror_descent.iteration == 1
    collector2.shutdown()
    with pytest.raises(ValueError, match="critic_steps must be an integer ≥ 1, got 0"):
        MirrorDescentStepper(stepper.mirror_descent, critic_loss=stepper.critic_loss,
                             critic_optimizer=stepper.critic_optimizer, critic_steps=0)


def test_the_trainers_frame_count_drives_the_max_kl_schedule():
    """MirrorDescentStepper(max_kl_schedule=...): step k of a Trainer runs with δ at the
    Trainer's frames (those of the batch included); every accepted KL is within it."""
    from torchrl_mirror.optim import MaxKLSchedule, Proximal

    bounds, kls = [], []

    def make(actor, critic, surrogate):
        md = MirrorDescent(surrogate, ConditionalDivergenceLoss(actor), max_kl=0.02)
        stepper = MirrorDescentStepper(
            md, **_critic(critic),
            max_kl_schedule=MaxKLSchedule(0.02, final=0.002, kind="linear"))
        step = stepper.step

        def recording_step(trainer, batch):
            info = step(trainer, batch)
            bounds.append(md.config.max_kl)
            kls.append(float(info["kl"]))
            return info
        stepper.step = recording_step
        return stepper

    _run(make, frames=4 * 256)
    assert bounds == pytest.approx([0.02 - 0.018 * k / 4 for k in (1, 2, 3, 4)], abs=1e-12)
    assert all(kl <= bound + 1e-12 for kl, bound in zip(kls, bounds, strict=True))
    actor = tabular_actor(torch.zeros(8, 3, dtype=torch.float64))
    proximal = Proximal(SurrogateLoss(actor), ConditionalDivergenceLoss(actor), lr=0.1)
    with pytest.raises(ValueError, match=r"max_kl_schedule needs a trust-region step .*"
                                         r"got Proximal"):
        MirrorDescentStepper(proximal, max_kl_schedule=MaxKLSchedule(0.01))
