r"""A known finite MDP as a batched TorchRL environment.

:class:`FiniteMDPEnv` runs ``batch_size`` independent copies of a
:class:`~torchrl_mirror.exact.FiniteMDP` in one tensor step, so sample-based losses can
be checked against the exact values of :mod:`torchrl_mirror.exact` on the same model.

The task is continuing (average reward): ``done`` is never set by the environment; add
``torchrl.envs.StepCounter(max_steps)`` for truncated rollouts.

Keys: ``"observation"`` (one-hot float [X] or, with ``observation="index"``, a long
scalar), ``"state"`` (always the long index), ``"action"`` (long index, or one-hot with
``action_encoding="one_hot"``), ``"reward"`` [1].

Example:
    >>> import torch
    >>> from torchrl_mirror.exact import FiniteMDP
    >>> env = FiniteMDPEnv(FiniteMDP.river_swim(6), batch_size=[4], seed=0)
    >>> td = env.rollout(5)
    >>> tuple(td["next", "observation"].shape)
    (4, 5, 6)
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, OneHot, Unbounded
from torchrl.envs import EnvBase

from torchrl_mirror.exact.mdp import FiniteMDP

__all__ = ["FiniteMDPEnv"]

_OBSERVATIONS = ("one_hot", "index")
_ACTIONS = ("categorical", "one_hot")


class FiniteMDPEnv(EnvBase):
    """Batched TorchRL env over a :class:`FiniteMDP`.

    Args:
        mdp: the known MDP.
        batch_size: number of independent copies stepped together.
        observation: ``"one_hot"`` (float [X]) or ``"index"`` (long scalar).
        action_encoding: ``"categorical"`` (long index) or ``"one_hot"``.
        initial_distribution: distribution of the first state, shape [X] (default uniform).
        seed: seed of the env's own generator.
        device: torch device of the env's tensors.
    """

    def __init__(
        self,
        mdp: FiniteMDP,
        batch_size: Sequence[int] | torch.Size = (),
        observation: str = "one_hot",
        action_encoding: str = "categorical",
        initial_distribution: torch.Tensor | None = None,
        seed: int | None = None,
        device: torch.device | str = "cpu",
    ) -> None:
        if observation not in _OBSERVATIONS:
            raise ValueError(f"observation must be one of {_OBSERVATIONS}, got {observation!r}")
        if action_encoding not in _ACTIONS:
            raise ValueError(
                f"action_encoding must be one of {_ACTIONS}, got {action_encoding!r}"
            )
        super().__init__(device=device, batch_size=torch.Size(batch_size))
        X, A = mdp.n_states, mdp.n_actions
        if initial_distribution is None:
            initial_distribution = torch.full((X,), 1.0 / X, dtype=torch.float64)
        initial_distribution = torch.as_tensor(initial_distribution, dtype=torch.float64)
        if (
            initial_distribution.shape != (X,)
            or (initial_distribution < 0).any()
            or abs(initial_distribution.sum().item() - 1) > 1e-9
        ):
            raise ValueError(f"initial_distribution must be a probability vector of size {X}")
        self.mdp = mdp
        self.observation_kind = observation
        self.action_encoding = action_encoding
        # The model is a constructor setting, not state: non-persistent buffers follow
        # .to() but stay out of state_dict(), so a collector's (or a Trainer's) checkpoint
        # of this env loads into a new one.
        self.register_buffer("_P", mdp.P.reshape(X * A, X).to(self.device), persistent=False)
        self.register_buffer("_r", mdp.r.to(self.device, torch.float32), persistent=False)
        self.register_buffer("_initial", initial_distribution.to(self.device),
                             persistent=False)
        self._generator = torch.Generator(device=self.device)
        if seed is not None:
            self._generator.manual_seed(seed)

        shape = self.batch_size
        if observation == "one_hot":
            obs_spec = OneHot(X, shape=(*shape, X), dtype=torch.float32, device=self.device)
        else:
            obs_spec = Categorical(X, shape=shape, dtype=torch.long, device=self.device)
        self.observation_spec = Composite(
            observation=obs_spec,
            state=Categorical(X, shape=shape, dtype=torch.long, device=self.device),
            shape=shape,
        )
        if action_encoding == "categorical":
            self.action_spec = Categorical(A, shape=shape, dtype=torch.long, device=self.device)
        else:
            self.action_spec = OneHot(A, shape=(*shape, A), dtype=torch.long, device=self.device)
        self.reward_spec = Unbounded(shape=(*shape, 1), dtype=torch.float32, device=self.device)

    def _observe(self, state: torch.Tensor) -> TensorDict:
        if self.observation_kind == "one_hot":
            obs = torch.nn.functional.one_hot(state, self.mdp.n_states).to(torch.float32)
        else:
            obs = state.clone()
        return TensorDict(
            {"observation": obs, "state": state}, batch_size=self.batch_size, device=self.device
        )

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n = max(1, self.batch_size.numel())
        state = torch.multinomial(
            self._initial.expand(n, -1), 1, replacement=True, generator=self._generator
        ).reshape(self.batch_size)
        if tensordict is not None and "_reset" in tensordict:
            reset = tensordict["_reset"].reshape(self.batch_size)
            state = torch.where(reset, state, tensordict["state"])
        return self._observe(state)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        state = tensordict["state"]
        action = tensordict["action"]
        if self.action_encoding == "one_hot":
            action = action.argmax(-1)
        row = (state * self.mdp.n_actions + action).reshape(-1)
        next_state = torch.multinomial(
            self._P[row], 1, replacement=True, generator=self._generator
        ).reshape(self.batch_size)
        out = self._observe(next_state)
        out.set("reward", self._r[state, action].unsqueeze(-1))
        done = torch.zeros((*self.batch_size, 1), dtype=torch.bool, device=self.device)
        out.set("done", done)
        out.set("terminated", done.clone())
        return out

    def _set_seed(self, seed: int | None) -> None:
        if seed is not None:
            self._generator.manual_seed(seed)
