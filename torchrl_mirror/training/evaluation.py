"""Deterministic evaluation on separate, separately seeded environments."""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = ["evaluate_policy"]


@torch.no_grad()
def evaluate_policy(actor: TensorDictModule, env: EnvBase, max_steps: int) -> float:
    """Mean return of one episode per copy of the batched ``env`` under the actor's
    deterministic action (the mode), at most ``max_steps`` steps each.

    The env must track ``episode_reward`` (RewardSum); each copy's first episode counts.
    """
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(max_steps, actor, break_when_any_done=False)
    done = rollout["next", "done"].squeeze(-1)
    returns = rollout["next", "episode_reward"].squeeze(-1)
    first = done.float().argmax(-1)
    finished = done.any(-1)
    last = torch.full_like(first, done.shape[-1] - 1)
    index = torch.where(finished, first, last)
    episode_returns = returns.gather(-1, index.unsqueeze(-1)).squeeze(-1)
    return episode_returns.mean().item()
