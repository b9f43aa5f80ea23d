r"""The native Atari backend: ale-py's C++ ``AtariVectorEnv`` under TorchRL's ``GymWrapper``
(``make_env(..., backend="ale_vector")``, a recipe's ``env.backend=ale_vector``).

``AtariVectorEnv`` steps all copies in C++ threads and renders the report's observation
itself: the grayscale frame, resized to 64×64. TorchRL then only scales it to [0, 1] and
flattens it to the 4096-vector, so the Python-side work per step is one call for the
whole batch. The scaling is :class:`~torchrl_mirror.envs.linear_resize.LinearResize` at
the frame's own size, where its resize is the identity: it maps uint8 to [0, 1] as
``ToTensorImage`` does and gives the gymnasium backend's bounded spec.

Its defaults are not v5's. :func:`v5_vector_settings` sets each one explicitly, to what
``gym.make("ALE/Breakout-v5")`` does:

| setting | v5 (the gymnasium backend) | AtariVectorEnv default |
|---|---|---|
| sticky actions | 0.25 | 0 |
| frame skip | 4 | 4 |
| no-op starts | none | up to 30 |
| FIRE on reset | no | yes |
| reward clipping | no | yes |
| max-pooling of the last frames | no | yes |
| episode per life | no (per game) | no |
| stacked frames | 1 | 4 |
| action set | minimal | minimal |
| episode cap | 108,000 emulator frames | 108,000 |

Autoreset is ``SameStep``: a copy that ends resets within the same ``step``, and TorchRL's
``GymWrapper`` puts the true last frame in ``("next", "observation")`` and hands out the
reset frame at the next step (``VecGymEnvTransform``), so no fake transition enters a
batch (the ``NextStep`` mode's trap, which ``tests/envs/test_ale_vector.py`` checks).

**Frames.** The emulators are the same: with sticky actions off, the same seed and the same
actions, the 210×160 grayscale frames equal the gymnasium backend's pixel for pixel
(tested). The resize differs: ale-py resizes in C++ with its own kernel, the
gymnasium backend with TorchRL's antialiased bilinear ``Resize``. Along a Breakout rollout
the two 64×64 frames differ by 0.007 on average (of a [0, 1] range) and by at most about
0.12 at the edges of the paddle, ball and bricks (``tests/envs/test_ale_vector.py``
bounds both).

**State.** ale-py's vector interface cannot save or restore its emulators, so
:func:`~torchrl_mirror.envs.snapshot.env_state` records that it could not
(:data:`NOT_RESTORABLE`) and a resumed run starts new episodes from there: its networks,
optimizers and RNG resume exactly, its emulators do not.

Example:
    >>> env = make_ale_vector_env("ALE/Breakout-v5", 2, seed=0, threads=1)
    >>> env.observation_spec["observation"].shape, env.action_spec.shape
    (torch.Size([2, 4096]), torch.Size([2, 4]))
"""

from __future__ import annotations

import os

import gymnasium as gym
import torch
from torchrl.envs import (
    EnvBase,
    ExcludeTransform,
    FlattenObservation,
    GymWrapper,
    RewardSum,
    TransformedEnv,
)

from torchrl_mirror.envs.linear_resize import LinearResize

__all__ = ["ATARI_BACKENDS", "NOT_RESTORABLE", "ale_game", "emulator_threads",
           "make_ale_vector_env", "v5_vector_settings"]

ATARI_BACKENDS = ("gymnasium", "ale_vector")
"""``env.backend`` settings: ``gymnasium`` (one ``gym.make("ALE/...")`` per copy in a
``SyncVectorEnv``, stepped in Python) or ``ale_vector`` (this module)."""

NOT_RESTORABLE = "ale_vector: emulator states cannot be saved"
"""What ``env_state`` records for an ``AtariVectorEnv``: a resume starts new episodes."""

_INFO_KEYS = ("env_id", "lives", "frame_number", "episode_frame_number")  # ale-py's info


def ale_game(env_id: str) -> str:
    """The ROM name ``AtariVectorEnv`` takes for a gymnasium ALE id, from its registration
    (``"ALE/SpaceInvaders-v5"`` → ``"space_invaders"``)."""
    import ale_py

    gym.register_envs(ale_py)
    spec = gym.spec(env_id)
    if "game" not in spec.kwargs:
        raise ValueError(f"env.id: {env_id!r} is not an ALE game")
    return spec.kwargs["game"]


def emulator_threads(threads: int, num_envs: int) -> int:
    """``0``: one emulator thread per core this process may use but one, which the
    Python side (TorchRL, the policy, the update) keeps, at least one and at most one per
    copy; a positive integer as given. (On a 2-core machine, two emulator threads beside
    the main one trained Breakout slower than one: ``benchmarks/atari_backends.py``.)"""
    if not isinstance(threads, int) or isinstance(threads, bool) or threads < 0:
        raise ValueError(f"env.emulator_threads must be an integer ≥ 0 (0: one per core but one), "
                         f"got {threads!r}")
    if threads == 0:
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
            os.cpu_count() or 1)
        return max(1, min(cores - 1, num_envs))
    return threads


def v5_vector_settings(frame_skip: int, repeat_action_probability: float,
                       image_size: int) -> dict:
    """``AtariVectorEnv`` keyword arguments giving v5's semantics (the module's table) and
    the report's ``image_size``² grayscale frame."""
    return {"frameskip": frame_skip, "repeat_action_probability": repeat_action_probability,
            "noop_max": 0, "use_fire_reset": False, "reward_clipping": False,
            "maxpool": False, "episodic_life": False, "stack_num": 1,
            "full_action_space": False, "max_num_frames_per_episode": 108_000,
            "grayscale": True, "img_height": image_size, "img_width": image_size,
            "autoreset_mode": "SameStep"}


def make_ale_vector_env(env_id: str, num_envs: int, seed: int | None = None,
                        device: torch.device | str = "cpu", frame_skip: int = 4,
                        repeat_action_probability: float = 0.25, image_size: int = 64,
                        threads: int = 0) -> EnvBase:
    """``num_envs`` copies of an ALE game in one ``AtariVectorEnv`` with v5's semantics,
    as a TorchRL env with the gymnasium backend's keys and specs: ``"observation"`` (the
    ``image_size``² frame in [0, 1], float32), a one-hot action and ``"episode_reward"``."""
    from ale_py.vector_env import AtariVectorEnv

    vector = AtariVectorEnv(ale_game(env_id), num_envs,
                            num_threads=emulator_threads(threads, num_envs),
                            **v5_vector_settings(frame_skip, repeat_action_probability,
                                                 image_size))
    # a SameStep vector env comes back as TransformedEnv(GymWrapper, VecGymEnvTransform)
    env = GymWrapper(vector, device=device)
    keys = {"in_keys": ["observation"]}
    for transform in (ExcludeTransform(*_INFO_KEYS),
                      LinearResize(image_size, flatten=False, **keys),  # uint8 → [0, 1]
                      FlattenObservation(-3, -1, **keys),  # [1, h, w] → [h·w]
                      RewardSum()):
        env.append_transform(transform)
    if not isinstance(env, TransformedEnv):  # pragma: no cover - torchrl's wrapping
        raise TypeError("make_ale_vector_env: GymWrapper did not wrap the SameStep env")
    if seed is not None:
        env.set_seed(seed)
    return env
