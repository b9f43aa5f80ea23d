"""FiniteMDPEnv: a known MDP as a batched TorchRL env that samples exactly P and r."""

from __future__ import annotations

import math

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from torchrl_mirror.envs import FiniteMDPEnv
from torchrl_mirror.exact import FiniteMDP


@pytest.mark.parametrize("observation", ["one_hot", "index"])
@pytest.mark.parametrize("action_encoding", ["categorical", "one_hot"])
def test_specs_are_consistent(observation, action_encoding):
    env = FiniteMDPEnv(
        FiniteMDP.garnet(5, 3, 2, seed=0), batch_size=[4], observation=observation,
        action_encoding=action_encoding, seed=0,
    )
    check_env_specs(env)


def test_transitions_and_rewards_follow_the_model():
    mdp = FiniteMDP.garnet(4, 2, 3, seed=1)
    n = 200_000
    env = FiniteMDPEnv(mdp, batch_size=[n], seed=0)
    td = env.reset()
    td["action"] = torch.randint(0, 2, (n,), generator=torch.Generator().manual_seed(0))
    out = env.step(td)
    x, a, y = td["state"], td["action"], out["next", "state"]
    assert torch.allclose(out["next", "reward"].squeeze(-1), mdp.r[x, a].float())
    assert torch.equal(out["next", "observation"].argmax(-1), y)
    for xi in range(4):
        for ai in range(2):
            rows = (x == xi) & (a == ai)
            freq = torch.bincount(y[rows], minlength=4).double() / rows.sum()
            p = mdp.P[xi, ai]
            se = (p * (1 - p) / rows.sum()).sqrt()
            assert ((freq - p).abs() <= 4 * se + 1e-12).all()


def test_initial_distribution_and_seeding():
    mdp = FiniteMDP.river_swim(6)
    start = torch.tensor([0, 0, 1.0, 0, 0, 0], dtype=torch.float64)
    env = FiniteMDPEnv(mdp, batch_size=[100], initial_distribution=start, seed=3)
    assert (env.reset()["state"] == 2).all()
    # transitions use the env's own generator; the random actions use torch's
    runs = []
    for env_seed in (7, 7, 8):
        torch.manual_seed(0)
        runs.append(FiniteMDPEnv(mdp, batch_size=[50], seed=env_seed).rollout(20))
    assert torch.equal(runs[0]["next", "state"], runs[1]["next", "state"])
    assert not torch.equal(runs[0]["next", "state"], runs[2]["next", "state"])
    with pytest.raises(ValueError, match="initial_distribution"):
        FiniteMDPEnv(mdp, initial_distribution=torch.ones(6))
    with pytest.raises(ValueError, match="observation must be one of"):
        FiniteMDPEnv(mdp, observation="pixels")


def test_long_rollout_visits_states_by_the_stationary_distribution():
    mdp = FiniteMDP.garnet(5, 2, 2, seed=2)
    env = FiniteMDPEnv(mdp, batch_size=[2000], seed=0)
    rollout = env.rollout(60)  # the env's random policy is uniform over actions
    nu = mdp.evaluate(mdp.uniform_policy()).nu
    states = rollout["next", "state"][:, 30:].reshape(-1)  # after burn-in
    freq = torch.bincount(states, minlength=5).double() / states.numel()
    assert (freq - nu).abs().max() < 4 * math.sqrt(0.25 / 2000) + 0.01
