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

L_i is drawn from copy i's own seed (the seed of its first seeded ``reset``, which a
vector env and TorchRL's ``set_seed`` give each copy, and each Ray or Hogwild worker,
apart), from a stream separate from the env's own random numbers.

Example:
    >>> import gymnasium as gym
    >>> env = StaggeredStart(gym.make("Pendulum-v1"))
    >>> _ = env.reset(seed=0)
    >>> cut = env.first_length
    >>> flags = [env.step(env.action_space.sample())[3] for _ in range(cut)]
    >>> flags.index(True) + 1 == cut and 1 <= cut <= 200
    True
    >>> _ = env.reset()
    >>> sum(env.step(env.action_space.sample())[3] for _ in range(200))  # a whole episode
    1
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

__all__ = ["StaggeredStart", "time_limit"]

_STREAM = 0x57A6  # keeps the draw of L apart from the env's own stream of the same seed


def time_limit(env_id: str) -> int:
    """The id's time limit T (``max_episode_steps``); ``ValueError`` naming the id and the
    setting when it has none (ALE games end by the emulator's frame cap, not a limit).

    Example:
        >>> time_limit("Pendulum-v1")
        200
    """
    limit = gym.spec(env_id).max_episode_steps
    if not limit:
        raise ValueError(f"env.stagger_starts: {env_id!r} has no time limit to stagger by")
    return int(limit)


class StaggeredStart(gym.Wrapper):
    """Truncate the first episode after ``first_length`` steps; later episodes are whole.

    Args:
        env: a gymnasium env with a time limit (``env.spec.max_episode_steps``).
        first_length: L, the first episode's length; ``None`` (default) draws it
            uniformly from 1 to the time limit at the first seeded ``reset`` (unseeded at
            the first step if no reset had a seed).

    "First" is the first episode that is stepped: resets before any step (TorchRL's
    seeding resets the env, then the collector resets it again) do not use up the cut.
    Its counters are plain attributes, so :func:`~torchrl_mirror.envs.env_state` saves
    them with the env and a resumed run cuts where the uninterrupted one would have.
    """

    def __init__(self, env: gym.Env, first_length: int | None = None) -> None:
        super().__init__(env)
        if env.spec is None or not env.spec.max_episode_steps:
            name = env.spec.id if env.spec is not None else type(env.unwrapped).__name__
            raise ValueError(f"env.stagger_starts: {name!r} has no time limit to stagger by")
        self.limit = int(env.spec.max_episode_steps)
        if first_length is not None and not 1 <= first_length <= self.limit:
            raise ValueError(f"first_length must be in [1, {self.limit}], got {first_length}")
        self.first_length = None if first_length is None else int(first_length)
        self.cut_pending = True  # until an episode has ended
        self.steps = 0           # steps into the current episode

    def _draw(self, seed: int | None) -> None:
        rng = np.random.default_rng(None if seed is None else [seed, _STREAM])
        self.first_length = int(rng.integers(1, self.limit + 1))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if self.first_length is None and seed is not None:
            self._draw(seed)
        self.steps = 0
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        if self.first_length is None:
            self._draw(None)
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        if self.cut_pending and self.steps >= self.first_length and not terminated:
            truncated = True
        if terminated or truncated:
            self.cut_pending = False
        return obs, reward, terminated, truncated, info
