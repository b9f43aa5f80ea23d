"""torchrl_mirror.training.evaluation: the mode and the sampled policy are evaluated as
asked, and a bad policy name is refused."""

from __future__ import annotations

import pytest
import torch

from torchrl_mirror.envs import make_env
from torchrl_mirror.models import make_actor
from torchrl_mirror.training import make_evaluator
from torchrl_mirror.training.evaluation import evaluate_policy


def _uniform_cartpole_actor():
    """A linear softmax policy with zero weights: π = (½, ½), its mode is action 0."""
    env = make_env("CartPole-v1", 1)
    actor = make_actor(4, env.action_spec_unbatched, [], "tanh")
    with torch.no_grad():
        for p in actor.parameters():
            p.zero_()
    return actor


def test_mode_pushes_one_way_and_the_sampled_policy_balances_longer():
    torch.manual_seed(0)
    actor = _uniform_cartpole_actor()
    mode = make_evaluator(actor, "CartPole-v1", 20, 500, seed=10_000)()
    sample = make_evaluator(actor, "CartPole-v1", 20, 500, seed=10_000, policy="sample")()
    assert 8 <= mode <= 11  # always pushing left topples the pole in about 9 steps
    assert sample > mode + 5  # random play lasts about 22 steps on average


def test_an_unknown_evaluation_policy_is_refused_with_its_name():
    with pytest.raises(ValueError, match="eval.policy must be one of .* got 'greedy'"):
        evaluate_policy(_uniform_cartpole_actor(), make_env("CartPole-v1", 2), 10, "greedy")
