"""The critic's regression fit, shared by the recipes that learn a value network.

Each epoch shuffles the batch and takes one optimizer step per minibatch on
``CriticLoss``, coeff · ‖V(s) − target‖² for the batch's ``value_target`` (e.g. GAE's).
Only the keys the loss reads are indexed, so a minibatch costs the critic's forward and
backward and little else.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from torchrl_mirror.models import make_critic
    >>> from torchrl_mirror.objectives import CriticLoss
    >>> torch.manual_seed(0)  # doctest: +ELLIPSIS
    <torch._C.Generator object at ...>
    >>> critic = make_critic(2, [16], "tanh")
    >>> x = torch.randn(512, 2)
    >>> batch = TensorDict({"observation": x, "value_target": x.sum(-1, keepdim=True)}, [512])
    >>> loss = CriticLoss(critic)
    >>> last = fit_critic(loss, torch.optim.Adam(critic.parameters(), 1e-2), batch, 20, 64)
    >>> last < 0.05
    True
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from torchrl_mirror.objectives import CriticLoss

__all__ = ["fit_critic"]


def fit_critic(
    loss: CriticLoss,
    optimizer: torch.optim.Optimizer,
    batch: TensorDictBase,
    epochs: int,
    minibatch_size: int,
    generator: torch.Generator | None = None,
) -> float:
    """``epochs`` shuffled passes over ``batch`` (flattened), one step per minibatch of
    ``minibatch_size``; returns the last minibatch's loss (NaN when ``epochs`` is 0)."""
    # the targets are in the batch: the critic's inputs and them are all a step reads
    flat = batch.reshape(-1).select(*loss.critic_network.in_keys, loss.tensor_keys.value_target)
    last = torch.tensor(float("nan"))
    for _ in range(epochs):
        for index in torch.randperm(flat.numel(), generator=generator).split(minibatch_size):
            optimizer.zero_grad()
            value = loss(flat[index])["loss_critic"]
            value.backward()
            optimizer.step()
            last = value.detach()
    return last.item()
