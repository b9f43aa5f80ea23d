"""``make_env(reward_scale=c)``: the learner reads c·r, the episode return stays the env's,
only the training envs scale, and a bad c is refused with its setting's name."""

import pytest
import torch
from omegaconf import OmegaConf

from torchrl_mirror.envs import make_env
from torchrl_mirror.training import env_options, training_env_options


def _rollout(reward_scale: float):
    env = make_env("Acrobot-v1", 3, seed=7, reward_scale=reward_scale)
    torch.manual_seed(0)
    return env.rollout(600, break_when_any_done=False)


def test_the_learner_reads_the_scaled_reward_and_the_episode_return_stays_raw():
    raw, scaled = _rollout(1.0), _rollout(0.1)
    torch.testing.assert_close(scaled["action"], raw["action"], rtol=0, atol=0)
    torch.testing.assert_close(scaled["next", "reward"], 0.1 * raw["next", "reward"],
                               rtol=1e-7, atol=0)
    assert not torch.equal(scaled["next", "reward"], raw["next", "reward"])
    torch.testing.assert_close(scaled["next", "episode_reward"],
                               raw["next", "episode_reward"], rtol=0, atol=0)
    assert raw["next", "episode_reward"].min() <= -500  # an episode ran to the time limit


def test_a_scale_of_one_adds_no_transform():
    assert len(make_env("CartPole-v1", 2, reward_scale=1.0).transform) == len(
        make_env("CartPole-v1", 2).transform)


@pytest.mark.parametrize("bad", [0.0, -0.1, float("nan"), float("inf")])
def test_a_scale_that_is_not_a_finite_positive_number_is_refused(bad):
    with pytest.raises(ValueError, match=r"^env.reward_scale must be a finite number > 0"):
        make_env("CartPole-v1", 1, reward_scale=bad)


def test_only_the_training_envs_get_the_scale():
    cfg = OmegaConf.create({"env": {"id": "Acrobot-v1", "reward_scale": 0.1}})
    assert training_env_options(cfg) == {"reward_scale": 0.1}
    assert "reward_scale" not in env_options(cfg)  # the evaluation reports the env's return
