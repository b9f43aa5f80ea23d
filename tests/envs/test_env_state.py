"""torchrl_mirror.envs.snapshot: a saved env, loaded into one built afresh (as a resumed
process builds it), steps exactly as the original does, resets and random numbers
included; and saving does not disturb the env it reads."""

from __future__ import annotations

import io

import gymnasium as gym
import numpy as np
import pytest
import torch
from torchrl.collectors import Collector
from torchrl.envs.utils import step_mdp

from torchrl_mirror.envs import VineSampler, env_state, load_env_state, make_env
from torchrl_mirror.envs.snapshot import gym_env_state, load_gym_env_state
from torchrl_mirror.models import make_actor
from torchrl_mirror.training import (
    collector_state,
    load_collector_state,
    load_rng_state,
    make_evaluator,
    rng_state,
)


def _through_disk(state):
    """What a checkpoint does to the state: torch.save, then torch.load on the CPU."""
    buffer = io.BytesIO()
    torch.save(state, buffer)
    buffer.seek(0)
    return torch.load(buffer, map_location="cpu", weights_only=False)


def _random_steps(env, start, n: int, seed: int):
    torch.manual_seed(seed)
    return env.rollout(n, auto_reset=False, tensordict=start.clone(), break_when_any_done=False)


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Pendulum-v1", "finite/RiverSwim-6",
                                    "MinAtar/Breakout-v1",
                                    pytest.param("ALE/Breakout-v5", marks=pytest.mark.slow)])
def test_a_new_env_loaded_with_the_state_steps_like_the_original(env_id):
    env = make_env(env_id, num_envs=3, seed=0)
    step = _random_steps(env, env.reset(), 40, seed=1)[..., -1]
    start = step_mdp(step)  # some way into the episodes, running returns and all
    saved = _through_disk(env_state(env))
    expected = _random_steps(env, start, 300, seed=2)
    fresh = make_env(env_id, num_envs=3, seed=123)  # another seed: only the state counts
    fresh.reset()
    unloaded = _random_steps(fresh, start, 300, seed=2)
    load_env_state(fresh, saved)
    got = _random_steps(fresh, start, 300, seed=2)
    for key in (("next", "observation"), ("next", "reward"), ("next", "done")):
        assert torch.equal(got[key], expected[key]), key
    assert not torch.equal(unloaded["next", "observation"], expected["next", "observation"])
    if env_id != "finite/RiverSwim-6":  # episodes ended and were reset within the 300 steps
        assert expected["next", "done"].any()


@pytest.mark.slow
@pytest.mark.parametrize("game", ["ALE/Breakout-v5", "ALE/SpaceInvaders-v5"])
def test_ale_sticky_actions_continue_exactly_and_saving_leaves_the_emulator_as_it_was(game):
    # ALE's cloneState omits the last action that sticky actions repeat; the snapshot
    # finds it by trial (and puts the emulator back): eight cut points, none may differ
    for trial in range(8):
        rng = np.random.default_rng(trial)
        envs = [gym.make(game, obs_type="grayscale") for _ in range(3)]
        for env in envs:
            env.reset(seed=trial)
        cut = int(rng.integers(1, 300))
        actions = rng.integers(envs[0].action_space.n, size=cut + 200)
        traces = [[], [], []]
        for t, action in enumerate(actions):
            if t == cut:
                saved = _through_disk(gym_env_state(envs[0]))  # env 0 read mid-run
                load_gym_env_state(envs[2], saved)  # env 2 jumps to env 0's state
            for k, env in enumerate(envs):
                if k == 2 and t < cut:
                    continue
                obs, reward, terminated, truncated, _ = env.step(int(action))
                traces[k].append((obs.copy(), reward))
                if terminated or truncated:
                    env.reset()
        untouched, read, loaded = traces
        assert all(np.array_equal(a[0], b[0]) and a[1] == b[1]
                   for a, b in zip(untouched, read, strict=True)), trial
        assert all(np.array_equal(a[0], b[0]) and a[1] == b[1]
                   for a, b in zip(read[cut:], loaded, strict=True)), trial


def test_a_collector_loaded_with_the_state_gives_the_batch_the_original_gives():
    def build():
        env = make_env("CartPole-v1", 4, seed=0)
        actor = make_actor(4, env.action_spec_unbatched)
        return Collector(env, actor, frames_per_batch=64, total_frames=-1,
                         track_traj_ids=False, auto_register_policy_transforms=False), actor

    torch.manual_seed(0)
    first, actor = build()
    batches = iter(first)
    next(batches)
    saved, rng = _through_disk(collector_state(first)), rng_state()
    expected = next(batches)
    torch.manual_seed(7)
    second, other = build()
    other.load_state_dict(actor.state_dict())
    load_collector_state(second, saved)
    load_rng_state(rng)
    got = next(iter(second))
    for key in ("observation", "action", ("next", "reward"), ("next", "episode_reward")):
        assert torch.equal(got[key], expected[key]), key
    # the running episode returns went on: the first step continues the saved episodes
    assert torch.equal(got["episode_reward"][:, 0], saved["carrier"]["episode_reward"])


def test_a_collector_refuses_a_state_from_another_env_by_name():
    small = Collector(make_env("CartPole-v1", 2, seed=0), None, frames_per_batch=8,
                      total_frames=-1)
    large = Collector(make_env("CartPole-v1", 3, seed=0), None, frames_per_batch=9,
                      total_frames=-1)
    with pytest.raises(ValueError, match="same env.id and env.num_envs"):
        load_collector_state(large, collector_state(small))


def test_the_evaluators_envs_continue_from_the_saved_state():
    torch.manual_seed(0)
    actor = make_actor(4, make_env("CartPole-v1").action_spec_unbatched)
    evaluate = make_evaluator(actor, "CartPole-v1", 3, 30, seed=10_000, policy="sample")
    evaluate()
    saved, rng = _through_disk(evaluate.state_dict()), rng_state()
    expected = [evaluate() for _ in range(3)]
    again = make_evaluator(actor, "CartPole-v1", 3, 30, seed=10_000, policy="sample")
    again.load_state_dict(saved)
    load_rng_state(rng)
    assert [again() for _ in range(3)] == expected
    assert make_evaluator(actor, "finite/RiverSwim-6", 1, 1, seed=0).state_dict() == {}


def test_an_env_without_a_known_state_is_named():
    from torchrl.envs import EnvBase

    class Custom(EnvBase):
        def _reset(self, td):  # pragma: no cover - never stepped
            raise NotImplementedError

        _step = _set_seed = _reset

    with pytest.raises(TypeError, match="no runtime state for Custom"):
        env_state(Custom())


@pytest.mark.parametrize("env_id", ["CartPole-v1",
                                    pytest.param("ALE/Breakout-v5", marks=pytest.mark.slow)])
def test_the_vine_sampler_continues_from_its_state_dict(env_id):
    torch.manual_seed(0)
    n_actions = 2 if env_id == "CartPole-v1" else 4
    obs_dim = 4 if env_id == "CartPole-v1" else 4096
    actor = make_actor(obs_dim, make_env("CartPole-v1").action_spec_unbatched
                       if n_actions == 2 else make_env(env_id).action_spec_unbatched)

    def sampler():
        return VineSampler(env_id, actor, n_states=4, rollout_length=5, seed=0)

    vine = sampler()
    vine.sample()
    saved, rng = _through_disk(vine.state_dict()), rng_state()
    expected = [vine.sample() for _ in range(2)]
    again = sampler()
    again.load_state_dict(saved)
    load_rng_state(rng)
    for want in expected:
        got = again.sample()
        for key in want.keys():  # noqa: SIM118 (iterating a TensorDict walks its rows)
            assert torch.equal(got[key], want[key]), key
