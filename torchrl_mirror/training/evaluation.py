"""Deterministic evaluation on separate, separately seeded environments."""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = ["evaluate_policy"]


@torch.no_grad()
def evaluate_policy(actor: TensorDictModule, env: EnvBase, max_steps: int) -> float:
    """Mean return of the first episode of each copy of the batched ``env`` under the
    actor's deterministic action (the mode), at most ``max_steps`` steps each.

    Steps one transition at a time and keeps nothing but the running returns, so memory
    stays flat however long the episodes (a pixel rollout of 10,000 steps would hold
    gigabytes). An episode still running at ``max_steps`` counts with its return so far.
    """
    n = env.batch_size.numel() if env.batch_size else 1
    returns = torch.zeros(n, dtype=torch.float64)
    finished = torch.zeros(n, dtype=torch.bool)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.reset()
        for _ in range(max_steps):
            # finished copies are reset by the env and their later episodes ignored
            step, td = env.step_and_maybe_reset(actor(td))
            reward = step["next", "reward"].reshape(n).double()
            returns += torch.where(finished, torch.zeros_like(reward), reward)
            finished |= step["next", "done"].reshape(n)
            if finished.all():
                break
    return returns.mean().item()
