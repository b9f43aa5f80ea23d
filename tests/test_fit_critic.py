"""torchrl_mirror.training.fit_critic: the shared regression fit of a value network."""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict

from torchrl_mirror.models import make_critic
from torchrl_mirror.objectives import CriticLoss
from torchrl_mirror.training import fit_critic


def _batch(n: int = 1000) -> TensorDict:
    g = torch.Generator().manual_seed(0)
    x = torch.randn(n, 3, generator=g)
    return TensorDict({"observation": x, "value_target": (x @ torch.tensor([[1.0], [-2.0],
                       [0.5]])), "action": torch.randn(n, 2, generator=g),
                       "next": {"reward": torch.randn(n, 1, generator=g)}}, [n])


def test_fit_critic_regresses_onto_the_target_with_one_step_per_minibatch():
    torch.manual_seed(0)
    critic = make_critic(3, [32], "tanh")
    loss = CriticLoss(critic)
    optimizer = torch.optim.Adam(critic.parameters(), lr=1e-2)
    steps = []
    optimizer.register_step_post_hook(lambda *_: steps.append(1))
    batch = _batch()
    before = loss(batch)["loss_critic"].item()
    last = fit_critic(loss, optimizer, batch, epochs=30, minibatch_size=128)
    assert len(steps) == 30 * math.ceil(1000 / 128)  # 8 minibatches per epoch
    after = loss(batch)
    assert after["loss_critic"].item() < before / 50 and last < before / 50
    assert after["explained_variance"].item() > 0.98


def test_fit_critic_with_no_epochs_leaves_the_critic_unchanged():
    critic = make_critic(3, [8], "tanh")
    state = {k: v.clone() for k, v in critic.state_dict().items()}
    last = fit_critic(CriticLoss(critic), torch.optim.Adam(critic.parameters()), _batch(), 0, 64)
    assert math.isnan(last)
    assert all(torch.equal(state[k], v) for k, v in critic.state_dict().items())
