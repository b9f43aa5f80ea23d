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
