"""Staggered starts: each training copy's first episode is cut at its own length, later
episodes are whole, the cut is a truncation, and the counters travel with env_state."""

import gymnasium as gym
import pytest
import torch

from torchrl_mirror.envs import StaggeredStart, env_state, load_env_state, make_env
from torchrl_mirror.training import env_options, training_env_options


def _rollout(env, steps, start):
    torch.manual_seed(0)
    return env.rollout(steps, auto_reset=False, tensordict=start.clone(),
                       break_when_any_done=False)


def _episode_ends(flags: torch.Tensor) -> list[list[int]]:
    """For each copy, the 1-based steps at which its episodes ended."""
    return [[int(t) + 1 for t in torch.nonzero(row).flatten()] for row in flags]


def _cuts(env) -> list[int]:
    return [copy.first_length for copy in env.base_env._env.envs]


def test_each_copy_is_cut_once_at_its_drawn_length_then_runs_whole_episodes():
    env = make_env("Pendulum-v1", 6, seed=3, stagger_starts=True)
    start = env.reset()
    lengths = _cuts(env)  # drawn from each copy's seed at the seeding reset
    assert len(set(lengths)) > 1 and all(1 <= n <= 200 for n in lengths)
    out = _rollout(env, 450, start)
    ends = _episode_ends(out["next", "truncated"].squeeze(-1))
    for copy, length in enumerate(lengths):
        assert ends[copy][:2] == [length, length + 200]  # cut, then a whole 200 steps
    assert not out["next", "terminated"].any()  # a truncation: GAE bootstraps through it


def test_the_cuts_follow_the_seed_and_differ_between_seeds():
    def cuts(seed):
        env = make_env("Pendulum-v1", 4, seed=seed, stagger_starts=True)
        env.reset()
        return _cuts(env)

    assert cuts(7) == cuts(7) and cuts(7) != cuts(8)  # workers seeded apart cut apart


def test_without_the_option_every_copy_stays_in_phase():
    env = make_env("Pendulum-v1", 3, seed=3)
    out = _rollout(env, 250, env.reset())
    assert _episode_ends(out["next", "truncated"].squeeze(-1)) == [[200]] * 3


def test_an_episode_that_ends_before_the_cut_uses_it_up():
    env = StaggeredStart(gym.make("CartPole-v1"), first_length=500)
    env.reset(seed=0)
    steps = 0
    while True:  # the zero action drops the pole within a few dozen steps
        steps += 1
        _, _, terminated, truncated, _ = env.step(0)
        if terminated or truncated:
            break
    assert terminated and not truncated and not env.cut_pending and steps < 500


def test_a_resumed_env_cuts_where_the_uninterrupted_one_does():
    env = make_env("Pendulum-v1", 4, seed=1, stagger_starts=True)
    start = env.reset()
    head = _rollout(env, 20, start)
    middle = head[..., -1]["next"].exclude("truncated", "terminated", "done").clone()
    saved = env_state(env)
    assert "'cut_pending': True" in str(saved)  # the counters are in the saved state
    first = _rollout(env, 250, middle)
    load_env_state(env, saved)
    again = _rollout(env, 250, middle)
    assert torch.equal(first["next", "truncated"], again["next", "truncated"])
    assert torch.equal(first["next", "observation"], again["next", "observation"])


@pytest.mark.parametrize("env_id,kwargs,message", [
    ("finite/RiverSwim-6", {}, "env.stagger_starts: 'finite/RiverSwim-6' is a continuing "
                               "finite MDP, with no episodes to stagger"),
    ("ALE/Breakout-v5", {"backend": "ale_vector"},
     "env.stagger_starts: env.backend=ale_vector steps its copies in C++; staggering needs "
     "env.backend=gymnasium"),
    ("ALE/Breakout-v5", {}, "env.stagger_starts: 'ALE/Breakout-v5' has no time limit to "
                            "stagger by"),
])
def test_envs_that_cannot_stagger_say_so_in_one_line(env_id, kwargs, message):
    with pytest.raises(ValueError) as err:
        make_env(env_id, 2, seed=0, stagger_starts=True, **kwargs)
    assert str(err.value) == message


def test_a_wrapped_env_without_a_time_limit_is_refused():
    from gymnasium.envs.classic_control import PendulumEnv

    with pytest.raises(ValueError, match="'PendulumEnv' has no time limit to stagger by"):
        StaggeredStart(PendulumEnv())


def test_only_the_training_envs_are_staggered():
    from omegaconf import OmegaConf

    cfg = OmegaConf.create({"env": {"id": "Pendulum-v1", "stagger_starts": True,
                                    "normalize": "none"}})
    assert training_env_options(cfg) == {"normalize": "none", "stagger_starts": True}
    assert env_options(cfg) == {"normalize": "none"}  # what the evaluation envs get
