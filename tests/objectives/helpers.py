"""Tabular softmax actors on the finite-MDP env, and batches drawn from μ exactly."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import ProbabilisticActor

from torchrl_mirror.envs import FiniteMDPEnv
from torchrl_mirror.exact import FiniteMDP


def tabular_actor(logits: torch.Tensor) -> ProbabilisticActor:
    """π(a|x) = softmax(logits[x]) for one-hot observations; ``logits`` is [X, A]."""
    X, A = logits.shape
    linear = torch.nn.Linear(X, A, bias=False)
    with torch.no_grad():
        linear.weight.copy_(logits.T.to(torch.float32))
    return ProbabilisticActor(
        TensorDictModule(linear, ["observation"], ["logits"]),
        in_keys=["logits"],
        distribution_class=torch.distributions.Categorical,
        return_log_prob=True,
    )


def policy_of(actor: ProbabilisticActor, n_states: int) -> torch.Tensor:
    """The actor's exact tabular policy, float64 [X, A]."""
    weight = actor.module[0].module.weight.detach().double()
    return torch.softmax(weight.T, -1)[:n_states]


def stationary_batch(
    mdp: FiniteMDP, behaviour: ProbabilisticActor, n: int, seed: int
) -> TensorDictBase:
    """n iid samples (x, a, r, x') with (x, a) ∼ μ of the behaviour policy.

    The env starts each copy from the behaviour's stationary ν and the behaviour acts
    once, sampling (a ProbabilisticActor outside a collector takes its mode unless told
    otherwise) and storing its logits and log-probabilities as a collector would.
    """
    nu = mdp.evaluate(policy_of(behaviour, mdp.n_states)).nu
    env = FiniteMDPEnv(mdp, batch_size=[n], initial_distribution=nu, seed=seed)
    torch.manual_seed(seed)
    td = env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        td = behaviour(td)
    return env.step(td)


def random_logits(mdp: FiniteMDP, seed: int, scale: float = 1.0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return scale * torch.randn(mdp.n_states, mdp.n_actions, generator=g, dtype=torch.float64)
