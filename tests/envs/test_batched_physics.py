"""``make_env(physics="batched")``: CartPole-v1's, Acrobot-v1's and Pendulum-v1's steps for
all copies in one NumPy call give the same transitions as gymnasium's copy-by-copy step,
bit for bit, through resets, time limits, staggered starts, action-changing wrappers and a
saved and restored env state; gymnasium's errors stay gymnasium's; other ids and bad
values are refused naming ``env.physics``."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from torchrl.envs.utils import step_mdp

from torchrl_mirror.envs import env_state, load_env_state, make_env
from torchrl_mirror.envs.batched_physics import (
    BatchedPhysicsVectorEnv,
    has_batched_physics,
    make_batched_vector_env,
)

IDS = ["CartPole-v1", "Acrobot-v1", "Pendulum-v1"]


def _actions(env_id: str, rng: np.random.Generator, obs: np.ndarray) -> np.ndarray:
    n = len(obs)
    if env_id == "CartPole-v1":
        return rng.integers(0, 2, n)
    if env_id == "Acrobot-v1":  # even copies at random (time limits), odd ones pumping
        pump = np.where(obs[:, 5] > 0, 2, 0)  # torque along θ̇2: reaches the goal
        return np.where((np.arange(n) % 2 == 0) | (rng.random(n) < 0.2),
                        rng.integers(0, 3, n), pump)
    return rng.uniform(-2.5, 2.5, (n, 1)).astype(np.float32)  # some beyond the ±2 clip


def _trajectory(vector, env_id: str, steps: int):
    """Observations, rewards, terminations and truncations of ``steps`` random steps from
    seed 3, finished copies reset by mask (as TorchRL's GymWrapper does)."""
    rng = np.random.default_rng(1)
    obs, _ = vector.reset(seed=3)
    seen, rows = [obs], []
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = vector.step(_actions(env_id, rng, obs))
        seen.append(obs)
        rows.append((reward, terminated, truncated))
        if (done := terminated | truncated).any():
            seen.append(vector.reset(options={"reset_mask": done})[0])
            obs = np.where(done[:, None], seen[-1], obs)
    rewards, terminated, truncated = (np.stack(x) for x in zip(*rows, strict=True))
    return np.stack(seen), rewards, terminated, truncated


@pytest.mark.parametrize("env_id", IDS)
def test_the_batched_step_equals_gymnasiums_bit_for_bit(env_id):
    n, steps = 8, 1200  # past Acrobot's 500-step and Pendulum's 200-step limits
    plain = SyncVectorEnv([lambda: gym.make(env_id)] * n, autoreset_mode=AutoresetMode.DISABLED)
    batched = make_batched_vector_env(env_id, n)
    ours, theirs = _trajectory(batched, env_id, steps), _trajectory(plain, env_id, steps)
    for name, a, b in zip(["observations", "rewards", "terminated", "truncated"],
                          ours, theirs, strict=True):
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    if env_id == "Pendulum-v1":
        assert theirs[3].any(axis=0).all()  # every copy reached the time limit
    elif env_id == "Acrobot-v1":
        assert theirs[3][:, ::2].any(axis=0).all()
        assert theirs[2].sum() >= 10 and (theirs[1] == 0).sum() == theirs[2].sum()  # goals
    else:  # CartPole: random actions fall within tens of steps
        assert theirs[2].sum(axis=0).min() >= 10


def test_changed_constants_step_the_plain_way():
    plain = SyncVectorEnv([lambda: gym.make("Acrobot-v1")] * 4,
                          autoreset_mode=AutoresetMode.DISABLED)
    batched = make_batched_vector_env("Acrobot-v1", 4)
    for vector in (plain, batched):
        for copy_ in vector.envs:
            copy_.unwrapped.book_or_nips = "nips"  # equations the batch does not have
    ours, theirs = _trajectory(batched, "Acrobot-v1", 300), _trajectory(plain, "Acrobot-v1", 300)
    assert all(np.array_equal(a, b) for a, b in zip(ours, theirs, strict=True))


def _torchrl_rollout(env_id: str, physics: str, stagger: bool, steps: int = 450):
    env = make_env(env_id, 4, seed=11, physics=physics, stagger_starts=stagger)
    torch.manual_seed(0)  # the same random actions both ways
    return env.rollout(steps, break_when_any_done=False)


@pytest.mark.parametrize("env_id", IDS)
def test_make_env_gives_the_same_rollout_with_staggered_starts(env_id):
    ours = _torchrl_rollout(env_id, "batched", stagger=True)
    theirs = _torchrl_rollout(env_id, "gymnasium", stagger=True)
    assert isinstance(make_env(env_id, 2, physics="batched").base_env._env,
                      BatchedPhysicsVectorEnv)
    for key in ["observation", "action", ("next", "observation"), ("next", "reward"),
                ("next", "terminated"), ("next", "truncated"), ("next", "episode_reward")]:
        assert torch.equal(ours[key], theirs[key]), key
    ended = "terminated" if env_id == "CartPole-v1" else "truncated"  # cuts and limits
    assert theirs["next", ended].any()


def _random_steps(env, start, n: int, seed: int):
    torch.manual_seed(seed)
    return env.rollout(n, auto_reset=False, tensordict=start.clone(), break_when_any_done=False)


@pytest.mark.parametrize("saved_physics", ["batched", "gymnasium"])
def test_a_saved_env_state_resumes_the_batched_env_exactly(saved_physics):
    # saved from either physics (a checkpoint from before the setting, too)
    env = make_env("Acrobot-v1", 3, seed=5, physics=saved_physics, stagger_starts=True)
    start = step_mdp(_random_steps(env, env.reset(), 130, seed=1)[..., -1])
    saved = env_state(env)
    expected = _random_steps(env, start, 600, seed=2)
    fresh = make_env("Acrobot-v1", 3, seed=99, physics="batched", stagger_starts=True)
    fresh.reset()
    load_env_state(fresh, saved)
    got = _random_steps(fresh, start, 600, seed=2)
    for key in (("next", "observation"), ("next", "reward"), ("next", "done")):
        assert torch.equal(got[key], expected[key]), key
    assert expected["next", "done"].any()


def test_only_cartpole_acrobot_and_pendulum_have_batched_physics():
    assert [has_batched_physics(i) for i in ["Acrobot-v1", "Pendulum-v1", "CartPole-v1",
                                             "MountainCar-v0", "nope-v0"]] == [
        True, True, True, False, False]


@pytest.mark.parametrize("env_id,physics,message", [
    ("MountainCar-v0", "batched",
     "env.physics=batched serves CartPole-v1, Acrobot-v1 and Pendulum-v1, got "
     "env.id='MountainCar-v0' (use env.physics=gymnasium)"),
    ("Acrobot-v1", "fast", "env.physics must be one of ['gymnasium', 'batched', 'auto'], "
     "got 'fast'"),
])
def test_bad_physics_is_refused_naming_the_setting(env_id, physics, message):
    with pytest.raises(ValueError) as err:
        make_env(env_id, 2, physics=physics)
    assert str(err.value) == message


def test_auto_batches_where_the_id_has_batched_physics():
    assert isinstance(make_env("Pendulum-v1", 2, physics="auto").base_env._env,
                      BatchedPhysicsVectorEnv)
    plain = make_env("MountainCar-v0", 2, physics="auto").base_env._env
    assert type(plain) is SyncVectorEnv


def test_copies_whose_constants_differ_step_the_plain_way():
    plain = SyncVectorEnv([lambda: gym.make("Pendulum-v1")] * 4,
                          autoreset_mode=AutoresetMode.DISABLED)
    batched = make_batched_vector_env("Pendulum-v1", 4)
    for vector in (plain, batched):
        vector.envs[2].unwrapped.dt = 0.02  # one copy integrates with a finer step
    ours, theirs = _trajectory(batched, "Pendulum-v1", 300), _trajectory(plain, "Pendulum-v1",
                                                                         300)
    assert all(np.array_equal(a, b) for a, b in zip(ours, theirs, strict=True))


def test_a_wrapper_that_changes_the_action_gets_gymnasiums_physics():
    from gymnasium.wrappers import RescaleAction

    def rescale(env):
        return RescaleAction(env, np.float32(-1), np.float32(1))  # it sees 2·a, not a

    plain = SyncVectorEnv([lambda: rescale(gym.make("Pendulum-v1"))] * 3,
                          autoreset_mode=AutoresetMode.DISABLED)
    batched = make_batched_vector_env("Pendulum-v1", 3, wrap=rescale)
    for vector in (plain, batched):
        vector.reset(seed=0)
    action = np.full((3, 1), 0.5, dtype=np.float32)
    assert np.array_equal(batched.step(action)[1], plain.step(action)[1])


def test_gymnasiums_errors_stay_gymnasiums():
    with pytest.raises(gym.error.ResetNeeded):  # a step before any reset
        make_batched_vector_env("Pendulum-v1", 2).step(np.zeros((2, 1), np.float32))
    plain = SyncVectorEnv([lambda: gym.make("Acrobot-v1")] * 2,
                          autoreset_mode=AutoresetMode.DISABLED)
    batched = make_batched_vector_env("Acrobot-v1", 2)
    for vector in (plain, batched):  # a float action: gymnasium's list index fails
        vector.reset(seed=0)
        with pytest.raises(TypeError):
            vector.step(np.array([0.7, 1.7]))
