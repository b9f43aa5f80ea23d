r"""Staggered starts: the first episode of each copy is cut short at a random length, so
that copies of a fixed-length env do not all stand at the same point of their episodes.

Pendulum-v1's episodes all last exactly 200 steps (a time limit, never a termination).
Copies that reset together therefore stay in phase for the whole run: with 32 copies
and 64 steps per copy and batch, one batch holds only steps 0–63 of every episode (the
swing-up), the next only steps 64–127, and so on, and each update sees a different
slice of the state distribution. Cutting copy i's first episode after L_i steps,
L_i ~ Uniform{1, …, T} (T the time limit), puts the copies at uniformly spread phases
from then on; every later episode is whole. The cut is a truncation (``truncated``,
not ``terminated``), so GAE bootstraps through it as through the time limit.

Example:
    >>> import gymnasium as gym
    >>> env = StaggeredStart(gym.make("Pendulum-v1"), first_length=3)
    >>> _ = env.reset(seed=0)
    >>> [env.step(env.action_space.sample())[3] for _ in range(3)]  # truncated flags
    [False, False, True]
    >>> _ = env.reset()
    >>> sum(env.step(env.action_space.sample())[3] for _ in range(200))  # a whole episode
    1
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

__all__ = ["StaggeredStart", "first_lengths"]


class StaggeredStart(gym.Wrapper):
    """Truncate the first episode after ``first_length`` steps; later episodes are whole.

    "First" is the first episode that is stepped: resets before any step (TorchRL's
    seeding resets the env, then the collector resets it again) do not use up the cut.
    Its counters are plain attributes, so :func:`~torchrl_mirror.envs.env_state` saves
    them with the env and a resumed run cuts where the uninterrupted one would have.
    """

    def __init__(self, env: gym.Env, first_length: int) -> None:
        super().__init__(env)
        if first_length < 1:
            raise ValueError(f"first_length must be ≥ 1, got {first_length}")
        self.first_length = int(first_length)
        self.cut_pending = True  # until an episode has ended
        self.steps = 0           # steps into the current episode

    def reset(self, **kwargs):
        self.steps = 0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        if self.cut_pending and self.steps >= self.first_length and not terminated:
            truncated = True
        if terminated or truncated:
            self.cut_pending = False
        return obs, reward, terminated, truncated, info


def first_lengths(env_id: str, num_envs: int, seed: int | None) -> list[int]:
    """L_i ~ Uniform{1, …, T} for each copy, T the id's time limit, from a generator
    seeded by ``seed``; ``ValueError`` naming the id when it has no time limit.

    Example:
        >>> lengths = first_lengths("Pendulum-v1", 4, seed=0)
        >>> len(lengths), all(1 <= n <= 200 for n in lengths)
        (4, True)
    """
    limit = gym.spec(env_id).max_episode_steps
    if not limit:
        raise ValueError(f"env.stagger_starts: {env_id!r} has no time limit to stagger by")
    rng = np.random.default_rng(0 if seed is None else seed)
    return [int(n) for n in rng.integers(1, limit + 1, size=num_envs)]
