"""MinAtar games through make_env: the flattened float grid, MinAtar's own dynamics
(rewards, game over), seeding, and the one-line error when the package is missing."""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np
import pytest
import torch

from torchrl_mirror.envs import make_env
from torchrl_mirror.envs.minatar import is_minatar
from torchrl_mirror.models import make_actor


def test_breakout_observations_are_the_games_grid_flattened_to_floats():
    env = make_env("MinAtar/Breakout-v1", num_envs=2, seed=0)
    assert env.observation_spec["observation"].shape == (2, 400)
    assert env.action_spec.shape == (2, 3)  # the minimal action set: noop, left, right
    rollout = env.rollout(50, break_when_any_done=False)
    obs = rollout["observation"]
    assert obs.dtype == torch.float32
    assert set(obs.unique().tolist()) <= {0.0, 1.0}
    # each copy's observation is its game's state, flattened (row, column, channel)
    last = rollout["next", "observation"][:, -1]
    for copy_, games_obs in zip(env.base_env._env.envs, last, strict=True):
        grid = copy_.unwrapped.game.state()
        np.testing.assert_array_equal(games_obs.numpy(), grid.reshape(-1).astype(np.float32))


def test_random_play_scores_and_ends_games_and_a_seed_fixes_the_games():
    def play(seed):
        torch.manual_seed(0)
        env = make_env("MinAtar/Breakout-v1", num_envs=4, seed=seed)
        return env.rollout(400, break_when_any_done=False)

    rollout = play(0)
    assert rollout["next", "done"].any() and rollout["next", "reward"].sum() > 0
    finished = rollout["next", "episode_reward"][rollout["next", "done"]]
    assert (finished >= 0).all()  # Breakout rewards are 0 or +1 per brick
    assert torch.equal(play(0)["next", "observation"], rollout["next", "observation"])
    assert not torch.equal(play(1)["next", "observation"], rollout["next", "observation"])


def test_the_recipes_policy_takes_the_flat_grid():
    env = make_env("MinAtar/Breakout-v1", num_envs=2, seed=0)
    actor = make_actor(400, env.action_spec_unbatched, [64, 64], "tanh")
    td = actor(env.reset())
    assert td["action"].shape == (2, 3)


def test_a_missing_minatar_package_is_one_line_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "minatar.gym", None)  # import fails as when absent
    monkeypatch.setattr(gym, "registry", {k: v for k, v in gym.registry.items()
                                          if not is_minatar(k)})
    with pytest.raises(ImportError, match=r"pip install 'torchrl-mirror\[minatar\]'"):
        make_env("MinAtar/Breakout-v1")
