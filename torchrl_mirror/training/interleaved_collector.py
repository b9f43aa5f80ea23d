r"""A collector that steps its env copies in groups, in turn, so that the emulators of one
group run while the policy acts on the other: on-policy batches, the same layout as
TorchRL's ``Collector``, less time waiting on either side.

TorchRL's single-process ``Collector`` alternates strictly: the policy acts on all
copies, then the env steps all copies, then the policy again. With an env whose step
runs in C++ threads (:class:`~torchrl_mirror.envs.ale_vector.AleVectorEnv`, whose
``send`` starts a step without waiting for it), the Python side (the policy, TorchRL's
step and reset bookkeeping) and the emulators can overlap instead. Split the copies into
G groups, each its own env; for step t of group g:

1. the policy acts on group g + 1's observation and starts its step (``send``);
2. group g's step, started one turn earlier, is received and post-processed by TorchRL
   (``step_and_maybe_reset``: reward sum, done flags, resets of finished copies).

So while group g + 1's emulators run, the main thread does group g's bookkeeping and
group g + 1's policy. Every action is drawn by the policy as it is when the batch
starts, and each batch ends with every group received: the batches are on-policy,
exactly as the ``Collector``'s (no step is in flight across an update). Per copy the
transitions are the ones a single env of all copies would give under a deterministic
policy (a stochastic one draws its samples in another order), if the groups are seeded
as its copies would be (:func:`make_env_groups`: group g's copy i gets seed
``seed + g·n/G + i``, as ``AtariVectorEnv`` seeds copy ``g·n/G + i``).

A batch is a TensorDict of shape ``[num_envs, frames_per_batch / num_envs]`` with the
keys of ``Collector(track_traj_ids=False)`` (the policy's outputs, ``"next"``), the
groups' copies concatenated along the first dimension in group order. An env without
``send`` works too (each group's step then runs when it is received), without the
overlap.

Example:
    >>> from torchrl_mirror.envs import make_env
    >>> from torchrl_mirror.models import make_actor
    >>> groups = make_env_groups(make_env, "ALE/Breakout-v5", 4, groups=2, seed=0,
    ...                          backend="ale_vector", emulator_threads=1)
    >>> actor = make_actor(4096, groups[0].action_spec_unbatched, hidden=(64,))
    >>> collector = InterleavedCollector(groups, actor, frames_per_batch=64,
    ...                                  total_frames=128)
    >>> for batch in collector:
    ...     print(tuple(batch.shape))
    (4, 16)
    (4, 16)
    >>> collector.shutdown()
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import EnvBase, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_mirror.envs.snapshot import env_state, is_restorable, load_env_state

__all__ = ["InterleavedCollector", "make_env_groups"]


def make_env_groups(make_env: Callable[..., EnvBase], env_id: str, num_envs: int, *,
                    groups: int, seed: int | None, **options) -> list[EnvBase]:
    """``groups`` envs of ``num_envs / groups`` copies each, group g seeded
    ``seed + g · num_envs / groups`` (so copy k of the whole gets the seed a single
    ``num_envs``-copy env gives it; ``None`` leaves them unseeded); ``options`` go to
    every ``make_env`` call."""
    if not isinstance(groups, int) or isinstance(groups, bool) or groups < 1:
        raise ValueError(f"make_env_groups: groups (collector.interleave) must be an integer "
                         f"≥ 1, got {groups!r}")
    if num_envs % groups:
        raise ValueError(f"make_env_groups: groups={groups} (collector.interleave) must divide "
                         f"num_envs={num_envs}")
    per_group = num_envs // groups
    return [make_env(env_id, per_group, seed=None if seed is None else seed + g * per_group,
                     **options) for g in range(groups)]


def _start(env: EnvBase, tensordict: TensorDictBase) -> None:
    """Begin the step of ``tensordict``'s action if the base env's class can (``send``),
    through the inverse transforms ``TransformedEnv.step`` would apply to it."""
    while isinstance(env, TransformedEnv):
        tensordict = env.transform.inv(tensordict.clone(False))
        env = env.base_env
    if callable(getattr(type(env), "send", None)):  # not an attribute a wrapper forwards
        env.send(tensordict)


class InterleavedCollector:
    """Collect on-policy batches from ``env_groups`` (same specs, ``n_g`` copies each),
    stepping them in turn so that one group's step runs while the policy acts on the next
    (the module docstring). Iterating yields ``[Σ n_g, T]`` TensorDicts, T =
    ``frames_per_batch / Σ n_g``, until ``total_frames`` (rounded up to whole batches)."""

    def __init__(self, env_groups: Sequence[EnvBase], policy: Callable, *,
                 frames_per_batch: int, total_frames: int,
                 exploration_type: ExplorationType = ExplorationType.RANDOM):
        if isinstance(env_groups, EnvBase) or len(env_groups) < 1:
            raise ValueError("InterleavedCollector: env_groups must be a non-empty list of "
                             f"envs, got {type(env_groups).__name__}")
        specs = {str(env.full_action_spec_unbatched) for env in env_groups}
        if len(specs) > 1:
            raise ValueError("InterleavedCollector: the env groups' action specs differ")
        self.env_groups = list(env_groups)
        self.num_envs = sum(env.batch_size.numel() for env in self.env_groups)
        if frames_per_batch < 1 or frames_per_batch % self.num_envs:
            raise ValueError(f"collector.frames_per_batch={frames_per_batch} must be a "
                             f"positive multiple of env.num_envs={self.num_envs}")
        if total_frames < 1 and total_frames != -1:
            raise ValueError(f"collector.total_frames must be ≥ 1 (or -1: endless), got "
                             f"{total_frames}")
        self.policy = policy
        self.frames_per_batch = frames_per_batch
        self.total_frames = total_frames
        self.exploration_type = exploration_type
        self.steps = frames_per_batch // self.num_envs
        self._current = [env.reset() for env in self.env_groups]  # what each acts on next
        self._frames = 0

    @torch.no_grad()
    def _act(self, g: int) -> None:
        with set_exploration_type(self.exploration_type):
            out = self.policy(self._current[g])
        if out is not self._current[g]:  # a policy that returns a new tensordict
            self._current[g].update(out)
        _start(self.env_groups[g], self._current[g])

    @torch.no_grad()
    def _batch(self) -> TensorDictBase:
        groups = len(self.env_groups)
        rows: list[list[TensorDictBase]] = [[] for _ in range(groups)]
        self._act(0)
        for t in range(self.steps):
            for g, env in enumerate(self.env_groups):
                nxt, t_next = (g + 1) % groups, t + (g + 1) // groups
                if t_next < self.steps and nxt != g:
                    self._act(nxt)  # runs while group g's step is in flight
                step, self._current[g] = env.step_and_maybe_reset(self._current[g])
                rows[g].append(step)
                if groups == 1 and t + 1 < self.steps:
                    self._act(0)
        return torch.cat([torch.stack(group, dim=1) for group in rows], dim=0)

    def __iter__(self) -> Iterator[TensorDictBase]:
        while self.total_frames == -1 or self._frames < self.total_frames:
            batch = self._batch()
            self._frames += batch.numel()
            yield batch

    # the runtime state a checkpoint keeps (training/resume.py calls these)
    def collector_state(self) -> dict[str, Any]:
        """Each group's env state and the step it acts on next."""
        return {"groups": [{"env": env_state(env),
                            "carrier": current.clone().to("cpu").to_dict(),
                            "batch_size": list(current.batch_size)}
                           for env, current in zip(self.env_groups, self._current,
                                                   strict=True)]}

    def load_collector_state(self, state: dict[str, Any]) -> None:
        """Put a collector built like the saved one back at the saved steps; groups whose
        env keeps no simulators (``env.backend=ale_vector``) start new episodes."""
        saved = state.get("groups")
        if saved is None or len(saved) != len(self.env_groups):
            raise ValueError(f"load_collector_state: the saved collector had "
                             f"{len(saved or [])} env groups, this one has "
                             f"{len(self.env_groups)} (collector.interleave must match)")
        inexact = False
        for g, (env, entry) in enumerate(zip(self.env_groups, saved, strict=True)):
            load_env_state(env, entry["env"])
            if not is_restorable(entry["env"]):
                inexact = True
                continue
            carrier = TensorDict.from_dict(entry["carrier"], batch_size=entry["batch_size"])
            self._current[g] = carrier.to(self._current[g].device)
        if inexact:
            warnings.warn("the saved env kept no emulator states (env.backend=ale_vector): "
                          "the resumed run starts new episodes, so it is not an exact resume",
                          stacklevel=2)

    def shutdown(self) -> None:
        for env in self.env_groups:
            if not env.is_closed:
                env.close()
