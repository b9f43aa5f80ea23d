r"""The native Atari backend: ale-py's C++ ``AtariVectorEnv`` as a TorchRL env
(``make_env(..., backend="ale_vector")``, a recipe's ``env.backend=ale_vector``).

``AtariVectorEnv`` steps all copies in C++ threads and renders the report's observation
itself: the grayscale frame, resized to 64×64. :class:`AleVectorEnv` then only scales it
to [0, 1] (x / 255, as ``ToTensorImage`` does) and flattens it to the 4096-vector, with
the gymnasium backend's keys and bounded specs, so the Python-side work per step is one
call for the whole batch. It replaces TorchRL's ``GymWrapper`` with four transforms
(``VecGymEnvTransform``, ``ExcludeTransform``, the scaling, ``FlattenObservation``), whose
transitions it reproduces bit for bit, at less Python per step; the difference is
measured in ``benchmarks/collection_ceiling.py``'s results.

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

Autoreset is ``SameStep``: a copy that ends resets within the same ``step``;
:class:`AleVectorEnv` puts the true last frame in ``("next", "observation")`` and hands
out the reset frame at the reset TorchRL's collector then calls, so no fake transition
enters a batch (the ``NextStep`` mode's trap, which ``tests/envs/test_ale_vector.py``
checks).

**Frames.** The emulators are the same: with sticky actions off, the same seed and the same
actions, the 210×160 grayscale frames equal the gymnasium backend's pixel for pixel
(tested). The resize differs: ale-py resizes in C++ with its own kernel, the
gymnasium backend with TorchRL's antialiased bilinear ``Resize``. Along the 60-step Breakout
rollout of ``tests/envs/test_ale_vector.py`` (which bounds both) the two 64×64 frames
differ by 0.007 on average (of a [0, 1] range) and by at most about 0.12, at the edges of
the paddle, ball and bricks; over 2,000 steps, by 0.0032 on average and 0.35 at most
(``benchmarks/resize_kernels.py``: ale-py draws the ball brighter and tighter).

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
import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, OneHot, Unbounded
from torchrl.envs import Compose, EnvBase, RewardSum, TransformedEnv

from torchrl_mirror.envs.atari import check_atari_settings

__all__ = ["ATARI_BACKENDS", "NOT_RESTORABLE", "AleVectorEnv", "ale_game", "emulator_threads",
           "make_ale_vector_env", "v5_vector_settings"]

ATARI_BACKENDS = ("gymnasium", "ale_vector")
"""``env.backend`` settings: ``gymnasium`` (one ``gym.make("ALE/...")`` per copy in a
``SyncVectorEnv``, stepped in Python) or ``ale_vector`` (this module)."""

NOT_RESTORABLE = "ale_vector: emulator states cannot be saved"
"""What ``env_state`` records for an ``AtariVectorEnv``: a resume starts new episodes."""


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


class AleVectorEnv(EnvBase):
    r"""A TorchRL env over ale-py's ``AtariVectorEnv`` (``SameStep`` autoreset), with the
    gymnasium backend's keys and specs, in one ``EnvBase`` instead of ``GymWrapper`` and
    four transforms.

    Each ``step`` sends the batch's actions (one-hot → index) to the C++ emulators (or
    receives the step :meth:`send` started) and turns the frames into the report's
    observation, the flattened frame in [0, 1]:

    .. math::  o = \mathrm{vec}(X) / 255 \in [0, 1]^{h w}.

    A copy that ends resets within the same C++ step; its last frame (ale-py's
    ``info["final_obs"]``) goes into ``("next", "observation")`` and its reset frame is
    kept for the ``reset`` that TorchRL's collector calls on done copies, so no fake
    transition enters a batch and no emulator is reset twice. A reset of a copy that did
    not just end resets that copy's emulator (ale-py's ``reset_mask``); a reset without a
    ``"_reset"`` mask resets them all. ``set_seed(s)`` resets copy ``i`` with seed
    ``s + i``, as ``GymWrapper`` does. Transitions are bit for bit those of
    ``GymWrapper(AtariVectorEnv)`` under the same seed (``tests/envs/test_ale_vector.py``)
    at less Python per step (``benchmarks/collection_ceiling.py``).

    Example:
        >>> from ale_py.vector_env import AtariVectorEnv
        >>> vector = AtariVectorEnv("breakout", 2, num_threads=1,
        ...                         **v5_vector_settings(4, 0.25, 64))
        >>> env = AleVectorEnv(vector, image_size=64)
        >>> env.rollout(3)["next", "observation"].shape
        torch.Size([2, 3, 4096])
    """

    def __init__(self, vector, image_size: int, device: torch.device | str = "cpu"):
        if getattr(vector, "autoreset_mode", None) is None or \
                str(getattr(vector.autoreset_mode, "value", vector.autoreset_mode)) != "SameStep":
            raise ValueError("AleVectorEnv: the AtariVectorEnv must autoreset SameStep "
                             f"(v5_vector_settings), got {vector.autoreset_mode!r}")
        frame = tuple(vector.single_observation_space.shape)
        if frame != (1, image_size, image_size):
            raise ValueError(f"AleVectorEnv: image_size={image_size} but the AtariVectorEnv "
                             f"renders {frame} frames (one grayscale frame of image_size², "
                             "v5_vector_settings)")
        n = vector.num_envs
        super().__init__(batch_size=torch.Size([n]), device=device)
        self.vector = vector
        self._pixels = image_size * image_size
        actions = int(vector.single_action_space.n)
        brightest = torch.full((n, self._pixels), 255, dtype=torch.uint8)
        self.observation_spec = Composite(
            observation=Bounded(low=torch.zeros(n, self._pixels), high=self._frames(brightest),
                                shape=(n, self._pixels), dtype=torch.float32, device=device),
            shape=(n,), device=device)
        self.action_spec = OneHot(actions, shape=(n, actions), dtype=torch.int64, device=device)
        self.reward_spec = Unbounded(shape=(n, 1), dtype=torch.float32, device=device)
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool, device=device)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(),
                                   shape=(n,), device=device)
        self._ended = np.zeros(n, dtype=bool)  # copies the last step ended (and reset)
        self._reset_frames: torch.Tensor | None = None  # their reset frames
        self._in_flight = False  # a step sent and not yet received
        self._started = False  # a full reset has happened (ale-py's partial resets need one)

    def _frames(self, frames) -> torch.Tensor:
        """uint8 frames [n, 1, h, w] → float32 observations [n, h·w] in [0, 1]."""
        flat = torch.as_tensor(frames).reshape(self.batch_size[0], self._pixels)
        return flat.to(self.device, torch.float32).mul_(1 / 255)

    def _flags(self, values: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(values).reshape(self.batch_size[0], 1).to(self.device)

    def send(self, tensordict: TensorDictBase) -> None:
        """Start the step of ``tensordict["action"]`` in the C++ emulators and return at
        once; the next ``step`` receives it (and does not read its own tensordict's action:
        pass the same one). Lets a collector overlap the emulators with other work
        (:class:`~torchrl_mirror.training.InterleavedCollector`, which applies a
        ``TransformedEnv``'s inverse transforms first)."""
        if self._in_flight:
            raise RuntimeError("AleVectorEnv.send: a step is already in flight; step() "
                               "receives it first")
        self.vector.send(tensordict.get("action").argmax(-1).cpu().numpy())
        self._in_flight = True

    def _not_in_flight(self, what: str) -> None:
        if self._in_flight:
            raise RuntimeError(f"AleVectorEnv.{what}: a step sent with send() is still in "
                               "flight; step() receives it first")

    def _set_seed(self, seed: int | None) -> None:
        self._not_in_flight("set_seed")
        self.vector.reset(seed=seed)
        self._started = True
        self._ended[:] = False
        self._reset_frames = None

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        self._not_in_flight("reset")
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if mask is None or not self._started:
            frames, _ = self.vector.reset()
            observation = self._frames(frames)
            self._ended[:] = False
            self._started = True
        else:
            mask = mask.reshape(-1).cpu().numpy()
            fresh = mask & ~self._ended  # asked to reset without having ended: reset now
            observation = self._reset_frames
            if fresh.any() or observation is None:
                # ale-py resets only the masked copies and reports the others' frames
                frames, _ = self.vector.reset(options={"reset_mask": fresh})
                current = self._frames(frames)
                observation = (current if observation is None else
                               torch.where(self._flags(fresh), current, observation))
            self._ended &= ~mask
        false = torch.zeros(self.batch_size[0], 1, dtype=torch.bool, device=self.device)
        return TensorDict({"observation": observation, "done": false,
                           "terminated": false.clone(), "truncated": false.clone()},
                          batch_size=self.batch_size, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not self._in_flight:
            self.send(tensordict)
        frames, reward, terminated, truncated, info = self.vector.recv()
        self._in_flight = False
        self._ended = terminated | truncated
        if self._ended.any():
            self._reset_frames = self._frames(frames)
            frames = np.where(self._ended[:, None, None, None], info["final_obs"], frames)
        terminated, truncated = self._flags(terminated), self._flags(truncated)
        return TensorDict({"observation": self._frames(frames),
                           "reward": self._flags(reward.astype(np.float32)),
                           "done": terminated | truncated, "terminated": terminated,
                           "truncated": truncated},
                          batch_size=self.batch_size, device=self.device)

    def close(self, *, raise_if_closed: bool = True) -> None:
        self.vector.close()
        super().close(raise_if_closed=raise_if_closed)


def make_ale_vector_env(env_id: str, num_envs: int, seed: int | None = None,
                        device: torch.device | str = "cpu", frame_skip: int = 4,
                        repeat_action_probability: float = 0.25, image_size: int = 64,
                        threads: int = 0) -> EnvBase:
    """``num_envs`` copies of an ALE game in one ``AtariVectorEnv`` with v5's semantics,
    as a TorchRL env with the gymnasium backend's keys and specs: ``"observation"`` (the
    ``image_size``² frame in [0, 1], float32), a one-hot action and ``"episode_reward"``
    (an :class:`AleVectorEnv` under TorchRL's ``RewardSum``)."""
    from ale_py.vector_env import AtariVectorEnv

    frame_skip, repeat_action_probability, image_size = check_atari_settings(
        frame_skip, repeat_action_probability, image_size)
    vector = AtariVectorEnv(ale_game(env_id), num_envs,
                            num_threads=emulator_threads(threads, num_envs),
                            **v5_vector_settings(frame_skip, repeat_action_probability,
                                                 image_size))
    env = TransformedEnv(AleVectorEnv(vector, image_size, device=device), Compose(RewardSum()))
    if seed is not None:
        env.set_seed(seed)
    return env
