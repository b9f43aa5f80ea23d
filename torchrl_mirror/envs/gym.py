r"""Gymnasium environments for the recipes: fast batched classic control and the report's
Atari pipeline (64×64 grayscale, flattened), all as TorchRL envs.

Batching uses ``GymWrapper`` over a gymnasium ``SyncVectorEnv`` with autoreset
DISABLED: TorchRL resets finished copies itself, so the transition into a terminal state
keeps its real next observation. (``GymEnv(id, num_envs=N)`` builds an AsyncVectorEnv
with NEXT_STEP autoreset, whose done transitions carry a zero next observation and one
fake zero-reward step per episode; ``tests/recipes/test_envs.py`` checks we avoid it.)

Ids ``finite/RiverSwim-6`` and ``finite/Garnet-20-4-3-s0`` build a
:class:`~torchrl_mirror.envs.FiniteMDPEnv` (continuing, one-hot observations), whose
exact model lets a recipe report the exact average reward of its policy.

MinAtar ids (``MinAtar/Breakout-v1``, the ``minatar`` extra) become flat float
vectors of their 10×10 boolean grids (:mod:`torchrl_mirror.envs.minatar`).

Atari frames become the report's 64×64 grayscale 4096-vector in [0, 1] (§4.2.3), with the
grayscale done by the emulator (``grayscale="emulator"``, the default) or by TorchRL's
``GrayScale`` on RGB frames (``"transform"``); :mod:`torchrl_mirror.envs.atari` has both.

Example:
    >>> env = make_env("CartPole-v1", num_envs=4, seed=0)
    >>> env.rollout(3)["observation"].shape
    torch.Size([4, 3, 4])
"""

from __future__ import annotations

import math

import gymnasium as gym
import torch
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from torchrl.envs import (
    Compose,
    DoubleToFloat,
    EnvBase,
    GymWrapper,
    ObservationNorm,
    RewardScaling,
    RewardSum,
    TransformedEnv,
)

from torchrl_mirror.envs.ale_vector import ATARI_BACKENDS, make_ale_vector_env
from torchrl_mirror.envs.atari import (
    V5_FRAME_SKIP,
    V5_STICKY_ACTIONS,
    atari_make_kwargs,
    atari_transforms,
    check_atari_settings,
    check_grayscale,
)
from torchrl_mirror.envs.batched_physics import (
    PHYSICS_MODES,
    BatchedPhysicsVectorEnv,
    batched_env_thunk,
    has_batched_physics,
)
from torchrl_mirror.envs.finite_ids import is_finite, parse_finite_id
from torchrl_mirror.envs.finite_mdp import FiniteMDPEnv
from torchrl_mirror.envs.minatar import is_minatar, minatar_transforms, register_minatar
from torchrl_mirror.envs.staggered_start import StaggeredStart, time_limit

__all__ = ["make_env", "is_atari", "check_env_id", "check_staggerable", "check_physics",
           "NORMALIZE_MODES", "bounds_normalization"]

NORMALIZE_MODES = ("none", "bounds")
"""``make_env``'s ``normalize=``: ``"none"`` (the observations as the env gives them) or
``"bounds"`` (:func:`bounds_normalization`)."""


def is_atari(env_id: str) -> bool:
    """Whether ``env_id`` names an ALE game (``ALE/...``), built with the report's pipeline."""
    return env_id.startswith("ALE/")


def check_env_id(env_id: str) -> None:
    """Raise ``ValueError`` naming ``env_id`` unless gymnasium (or, for ``finite/...``
    ids, :func:`~torchrl_mirror.envs.finite_ids.parse_finite_id`) knows it."""
    if is_finite(env_id):
        parse_finite_id(env_id)
        return
    if is_atari(env_id):
        import ale_py

        gym.register_envs(ale_py)
    if is_minatar(env_id):
        register_minatar()
    if env_id not in gym.registry:
        close = [k for k in gym.registry if k.split("/")[-1].lower().startswith(
            env_id.split("/")[-1][:4].lower())][:5]
        hint = f"; did you mean one of {close}?" if close else ""
        raise ValueError(f"env.id: unknown gymnasium environment {env_id!r}{hint}")


def check_staggerable(env_id: str, backend: str = "gymnasium") -> None:
    """Raise ``ValueError`` naming ``env.stagger_starts`` unless ``env_id`` is a gymnasium id
    with a time limit stepped in a ``SyncVectorEnv`` (not a finite MDP, which is
    continuing, nor ``backend="ale_vector"``)."""
    if is_finite(env_id):
        raise ValueError(f"env.stagger_starts: {env_id!r} is a continuing finite MDP, with no "
                         "episodes to stagger")
    if backend == "ale_vector":
        raise ValueError("env.stagger_starts: env.backend=ale_vector steps its copies in C++; "
                         "staggering needs env.backend=gymnasium")
    time_limit(env_id)


def check_physics(env_id: str, physics: str) -> None:
    """Raise ``ValueError`` naming ``env.physics`` unless it is one of
    :data:`~torchrl_mirror.envs.batched_physics.PHYSICS_MODES`, and ``"batched"`` only for
    an id with batched physics (CartPole-v1, Acrobot-v1, Pendulum-v1)."""
    if physics not in PHYSICS_MODES:
        raise ValueError(f"env.physics must be one of {list(PHYSICS_MODES)}, got {physics!r}")
    # "auto" is "batched" where has_batched_physics(env_id), "gymnasium" elsewhere
    if physics == "batched" and not has_batched_physics(env_id):
        raise ValueError("env.physics=batched serves CartPole-v1, Acrobot-v1 and Pendulum-v1, "
                         f"got "
                         f"env.id={env_id!r} (use env.physics=gymnasium)")


def _single(env_id: str, atari_kwargs: dict, stagger: bool = False):
    def build():
        if is_atari(env_id):
            import ale_py

            gym.register_envs(ale_py)
            env = gym.make(env_id, **atari_kwargs)
        else:
            env = gym.make(env_id)  # MinAtar ids: registered by check_env_id
        return StaggeredStart(env) if stagger else env

    return build


def bounds_normalization(env: EnvBase) -> ObservationNorm:
    r"""TorchRL's ``ObservationNorm`` mapping each observation coordinate with finite
    bounds :math:`[l, h]` in the env's spec onto :math:`[-1, 1]`,
    :math:`x \mapsto (x - (h + l)/2) / ((h - l)/2)`; unbounded coordinates pass unchanged.

    A fixed map, the same for training and evaluation envs and with nothing to fit or to
    checkpoint (unlike running statistics). Acrobot-v1's angular velocities, bounded by
    4π and 9π, come to the scale of its cosines and sines.

    Example:
        >>> env = make_env("Acrobot-v1", num_envs=1)
        >>> norm = bounds_normalization(env)
        >>> norm.scale
        tensor([ 1.0000,  1.0000,  1.0000,  1.0000, 12.5664, 28.2743])
    """
    box = env.observation_spec_unbatched["observation"].space
    low, high = box.low.double(), box.high.double()
    finite = torch.isfinite(low) & torch.isfinite(high) & (high > low)
    loc = torch.where(finite, (high + low) / 2, torch.zeros_like(low))
    scale = torch.where(finite, (high - low) / 2, torch.ones_like(low))
    return ObservationNorm(loc=loc.float(), scale=scale.float(), in_keys=["observation"],
                           standard_normal=True)


def is_reward_scale(value: object) -> bool:
    """Whether ``value`` can be ``make_env``'s ``reward_scale``: a finite number > 0 (not
    a bool). The one test ``make_env`` and the recipes' config check share.

    Example:
        >>> is_reward_scale(0.1), is_reward_scale(0), is_reward_scale(float("nan"))
        (True, False, False)
    """
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and value > 0)


def _scale_rewards(env: TransformedEnv, reward_scale: float) -> TransformedEnv:
    """``env`` with TorchRL's ``RewardScaling(0, reward_scale)`` appended (after its
    ``RewardSum``, which keeps summing the unscaled reward); ``env`` itself at 1."""
    if reward_scale != 1.0:
        env.append_transform(RewardScaling(loc=0.0, scale=reward_scale))
    return env


def make_env(
    env_id: str,
    num_envs: int = 1,
    seed: int | None = None,
    device: torch.device | str = "cpu",
    frame_skip: int = V5_FRAME_SKIP,
    repeat_action_probability: float = V5_STICKY_ACTIONS,
    image_size: int = 64,
    grayscale: str = "emulator",
    normalize: str = "none",
    backend: str = "gymnasium",
    emulator_threads: int = 0,
    stagger_starts: bool = False,
    reward_scale: float = 1.0,
    physics: str = "gymnasium",
) -> EnvBase:
    """A batched TorchRL env over ``num_envs`` copies of ``env_id``.

    Observations are under ``"observation"``; ``"episode_reward"`` (RewardSum) tracks
    episodes (there is no StepCounter: nothing reads a step count, and on CartPole it
    cost 4% of the collector's frames/s). Atari ids (``ALE/...``) get the
    report's pixel pipeline (``grayscale``: ``"emulator"`` or ``"transform"``, see
    :mod:`torchrl_mirror.envs.atari`) and v5's sticky actions / frame skip unless
    overridden (``frame_skip`` an integer ≥ 1, ``repeat_action_probability`` in [0, 1];
    other ids check them and then ignore them). ``backend="ale_vector"`` builds ALE ids
    with ale-py's C++ ``AtariVectorEnv`` instead (v5's semantics set explicitly, the
    grayscale and resize done by the emulator, ``emulator_threads`` C++ threads, 0: one
    per core but one; see :mod:`torchrl_mirror.envs.ale_vector`). MinAtar ids
    (``MinAtar/...``) get their grid flattened to float32
    (:mod:`torchrl_mirror.envs.minatar`). ``normalize="bounds"`` maps the observation's
    bounded coordinates onto [-1, 1] (:func:`bounds_normalization`). ``stagger_starts``
    cuts each copy's first episode at a random length within the id's time limit
    (:class:`~torchrl_mirror.envs.StaggeredStart`), for training envs of fixed-length
    episodes; evaluation envs should not set it. ``reward_scale`` multiplies the reward
    the learner reads (TorchRL's ``RewardScaling``, r ← c·r) after ``RewardSum``, so
    ``"episode_reward"`` stays the env's own return; training envs only.
    ``physics="batched"`` computes CartPole-v1's, Acrobot-v1's or Pendulum-v1's step for
    all copies in one NumPy call (:mod:`torchrl_mirror.envs.batched_physics`: gymnasium's
    equations, bit for bit the same transitions) instead of copy by copy; ``"auto"`` does
    so where the id has batched physics.
    """
    if normalize not in NORMALIZE_MODES:
        raise ValueError(f"env.normalize must be one of {list(NORMALIZE_MODES)}, "
                         f"got {normalize!r}")
    check_env_id(env_id)
    if num_envs < 1:
        raise ValueError(f"env.num_envs must be ≥ 1, got {num_envs}")
    check_grayscale(grayscale)
    if not is_reward_scale(reward_scale):
        raise ValueError(f"env.reward_scale must be a finite number > 0, got {reward_scale}")
    if backend not in ATARI_BACKENDS:
        raise ValueError(f"env.backend must be one of {list(ATARI_BACKENDS)}, got {backend!r}")
    if stagger_starts:
        check_staggerable(env_id, backend)
    check_physics(env_id, physics)
    frame_skip, repeat_action_probability, image_size = check_atari_settings(
        frame_skip, repeat_action_probability, image_size)
    if backend == "ale_vector":
        if not is_atari(env_id):
            raise ValueError(f"env.backend=ale_vector serves ALE ids (ALE/...), got {env_id!r}")
        if grayscale != "emulator":
            raise ValueError("env.backend=ale_vector renders grayscale in the emulator: "
                             f"env.grayscale must be 'emulator', got {grayscale!r}")
        env = make_ale_vector_env(env_id, num_envs, seed=seed, device=device,
                                  frame_skip=frame_skip,
                                  repeat_action_probability=repeat_action_probability,
                                  image_size=image_size, threads=emulator_threads)
        if normalize == "bounds":
            env.insert_transform(len(env.transform) - 1, bounds_normalization(env))
        return _scale_rewards(env, reward_scale)
    if is_finite(env_id):  # a known finite MDP: continuing, exact ρ(π) available
        env = FiniteMDPEnv(parse_finite_id(env_id), batch_size=[num_envs], seed=seed,
                           device=device)
        return _scale_rewards(TransformedEnv(env, Compose(RewardSum())), reward_scale)
    atari_kwargs = atari_make_kwargs(frame_skip, repeat_action_probability, grayscale)
    if physics == "batched" or (physics == "auto" and has_batched_physics(env_id)):
        vector = BatchedPhysicsVectorEnv(
            [batched_env_thunk(env_id, StaggeredStart if stagger_starts else None)] * num_envs)
    else:
        vector = SyncVectorEnv([_single(env_id, atari_kwargs, stagger_starts)] * num_envs,
                               autoreset_mode=AutoresetMode.DISABLED)
    env = GymWrapper(vector, device=device)
    transforms = []
    if is_atari(env_id):
        transforms += atari_transforms(image_size, grayscale)
    elif is_minatar(env_id):
        transforms += minatar_transforms()
    else:
        transforms.append(DoubleToFloat())
    transforms.append(RewardSum())
    env = TransformedEnv(env, Compose(*transforms))
    if normalize == "bounds":
        env.insert_transform(len(env.transform) - 1, bounds_normalization(env))
    if seed is not None:
        env.set_seed(seed)
    return _scale_rewards(env, reward_scale)
