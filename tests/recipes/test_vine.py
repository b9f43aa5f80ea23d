"""Vine sampling: branch returns are the true discounted returns from restored states, and
the branches of one state share their random numbers."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from torchrl.data import OneHot

from torchrl_mirror.envs import VineSampler
from torchrl_mirror.envs.vine import _Snapshot
from torchrl_mirror.models import make_actor

pytestmark = pytest.mark.slow  # vine sampling: slow tier


def test_one_step_branches_give_the_reward_and_zero_mean_advantages():
    torch.manual_seed(0)
    actor = make_actor(4, OneHot(2))
    vine = VineSampler("CartPole-v1", actor, n_states=4, rollout_length=1, stride=3, seed=1)
    batch = vine.sample()
    assert torch.equal(batch["q_values"], torch.ones(4, 2))  # CartPole pays 1 per step
    probs = torch.softmax(batch["logits"], -1)
    assert torch.allclose((probs * batch["advantage_per_action"]).sum(-1), torch.zeros(4),
                          atol=1e-6)
    assert vine.last_frames == 4 * (3 + 2)


@pytest.mark.parametrize("env_id", ["CartPole-v1", "ALE/Breakout-v5"])
def test_snapshots_restore_the_simulator_exactly(env_id):
    """Two branches from one snapshot under the same actions replay identically, and a
    branch under other actions diverges (CartPole at once; on Breakout the paddle moves
    right instead of left, so the frames part within the sequence)."""
    import ale_py

    gym.register_envs(ale_py)
    env = gym.make(env_id)
    env.reset(seed=0)
    for _ in range(5):
        env.step(1)
    snapshot = _Snapshot(env)
    if "CartPole" in env_id:
        actions, others = [1, 0, 1, 1, 0, 1, 0, 0], [0, 0, 1, 1, 0, 1, 0, 0]
    else:  # FIRE, then RIGHT, or FIRE, then LEFT
        actions, others = [1, 2, 2, 2, 2, 2, 2, 2], [1, 3, 3, 3, 3, 3, 3, 3]

    def replay(sequence):
        branch = snapshot.restore()
        return [np.asarray(branch.step(a)[0]).copy() for a in sequence]

    first, second, other = replay(actions), replay(actions), replay(others)
    assert all(np.array_equal(x, y) for x, y in zip(first, second, strict=True))
    assert not np.array_equal(first[-1], other[-1])
    if "CartPole" in env_id:
        assert not np.array_equal(first[0], other[0])  # the first action already differs
    else:
        assert np.array_equal(first[0], other[0])  # the same FIRE, the same frame


def test_vine_rejects_what_it_cannot_do():
    actor = make_actor(3, OneHot(2))
    with pytest.raises(ValueError, match="no discrete action space"):
        VineSampler("Pendulum-v1", actor)
    with pytest.raises(ValueError, match="vine.n_states"):
        VineSampler("CartPole-v1", actor, n_states=0)


def test_an_ale_snapshot_restores_into_another_emulator_with_its_rng():
    """Vine branches on Atari run in separate emulators: a state cloned in one and
    restored in another (sticky-action RNG included) replays identically."""
    import ale_py

    gym.register_envs(ale_py)
    source = gym.make("ALE/Breakout-v5", repeat_action_probability=0.25)
    source.reset(seed=0)
    for action in [1, 2, 2, 3]:
        source.step(action)
    snapshot = _Snapshot(source)
    other = gym.make("ALE/Breakout-v5", repeat_action_probability=0.25)
    other.reset(seed=123)  # a different emulator with a different RNG
    actions = [1, 3, 3, 2, 2, 0, 1, 3, 2, 2]
    runs = []
    for target in (None, other):
        env = snapshot.restore(into=target)
        runs.append([np.asarray(env.step(a)[0]).copy() for a in actions])
    assert all(np.array_equal(x, y) for x, y in zip(*runs, strict=True))


def test_atari_vine_sees_the_seed_pipeline_and_shares_random_numbers():
    from torchrl_mirror.envs import make_env

    torch.manual_seed(0)
    actor = make_actor(64 * 64, OneHot(4), [8])
    vine = VineSampler("ALE/Breakout-v5", actor, n_states=2, rollout_length=4, stride=2, seed=0)
    batch = vine.sample()
    assert batch["observation"].shape == (2, 4096) and batch["advantage_per_action"].shape == (2, 4)
    # the branches' observations come from the same TorchRL pipeline as make_env's
    start = make_env("ALE/Breakout-v5", 1, seed=0).reset()["observation"][0]
    raw, _ = gym.make("ALE/Breakout-v5", obs_type="grayscale").reset(seed=0)
    assert torch.allclose(torch.as_tensor(vine._observe(raw[None])[0]), start, atol=1e-6)
    # two samplers with the same seed and actor give the same batch (common random numbers)
    again = VineSampler("ALE/Breakout-v5", actor, n_states=2, rollout_length=4, stride=2,
                        seed=0).sample()
    assert torch.equal(batch["q_values"], again["q_values"])
    assert torch.equal(batch["observation"], again["observation"])


@pytest.mark.parametrize("grayscale", ["emulator", "transform"])
def test_the_vine_builds_frames_the_way_make_env_is_told_to(grayscale):
    from torchrl_mirror.envs import make_env

    actor = make_actor(64 * 64, OneHot(4), [8])
    vine = VineSampler("ALE/Breakout-v5", actor, n_states=1, rollout_length=1, stride=1,
                       seed=0, grayscale=grayscale)
    start = make_env("ALE/Breakout-v5", 1, seed=0, grayscale=grayscale).reset()["observation"]
    raw, _ = vine._trunk.reset(seed=0)
    assert raw.ndim == (2 if grayscale == "emulator" else 3)
    assert torch.allclose(torch.as_tensor(vine._observe(raw[None])), start, atol=1e-6)


def test_classic_control_vine_takes_and_ignores_the_atari_settings():
    actor = make_actor(4, OneHot(2))
    vine = VineSampler("CartPole-v1", actor, n_states=2, rollout_length=3, seed=0,
                       grayscale="transform", image_size=32)  # as the recipe passes them
    assert vine.sample()["observation"].shape == (2, 4)
    with pytest.raises(ValueError, match="env.grayscale must be one of"):
        VineSampler("CartPole-v1", actor, grayscale="rgb")
