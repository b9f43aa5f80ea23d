"""make_env(normalize="bounds"): bounded observation coordinates land on [-1, 1] by the
spec's own bounds, unbounded ones pass through, and a bad mode is one line."""

from __future__ import annotations

import math

import pytest
import torch

from torchrl_mirror.envs import make_env


def _rollout(env_id, normalize):
    torch.manual_seed(0)
    env = make_env(env_id, num_envs=2, seed=3, normalize=normalize)
    return env.rollout(60, break_when_any_done=False)["next", "observation"]


def test_acrobot_velocities_are_divided_by_their_bounds_and_the_rest_kept():
    raw, scaled = _rollout("Acrobot-v1", "none"), _rollout("Acrobot-v1", "bounds")
    scale = torch.tensor([1, 1, 1, 1, 4 * math.pi, 9 * math.pi])
    torch.testing.assert_close(scaled, raw / scale, rtol=1e-6, atol=1e-7)
    assert not torch.equal(scaled, raw)


def test_cartpole_keeps_its_unbounded_velocities_and_scales_position_and_angle():
    raw, scaled = _rollout("CartPole-v1", "none"), _rollout("CartPole-v1", "bounds")
    torch.testing.assert_close(scaled[..., [1, 3]], raw[..., [1, 3]])
    torch.testing.assert_close(scaled[..., 0], raw[..., 0] / 4.8)
    torch.testing.assert_close(scaled[..., 2], raw[..., 2] / (24 * 2 * math.pi / 360))


def test_the_spec_and_the_recipe_policy_see_the_same_shape():
    env = make_env("Pendulum-v1", num_envs=2, normalize="bounds")
    assert env.observation_spec["observation"].shape == (2, 3)
    assert env.rollout(5)["observation"][..., 2].abs().max() <= 1


def test_a_bad_mode_names_the_setting():
    with pytest.raises(ValueError, match=r"env.normalize must be one of \['none', 'bounds'\], "
                                         r"got 'zscore'"):
        make_env("CartPole-v1", normalize="zscore")
