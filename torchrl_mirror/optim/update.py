r"""What every policy update object shares: the protocol and its state handling.

An update object (:class:`~torchrl_mirror.optim.TrustRegion`,
:class:`~torchrl_mirror.optim.Proximal`, :class:`~torchrl_mirror.optim.ClosedForm`)
moves a TorchRL actor's parameters from one batch at a time:

* ``step(batch) -> TensorDict`` of detached diagnostics (with ``iteration``);
* ``parameters()``: the actor's parameters it moves;
* ``state_dict()`` / ``load_state_dict()``: the *state* (iteration count, the inner
  optimizer's moments, the minibatch RNG). Settings come from the constructor and stay:
  a resumed run uses the new run's ``max_kl``, ``lr``, ... The saved dict also records
  the settings (``config``), for the record.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import asdict

import torch
from tensordict import TensorDict, TensorDictBase

from torchrl_mirror.objectives import ConditionalDivergenceLoss, SurrogateLoss
from torchrl_mirror.optim.state import load_optimizer_state

__all__ = ["PolicyUpdate", "actor_parameters", "check_policy_losses", "minibatches"]


def actor_parameters(loss) -> list[torch.nn.Parameter]:
    """The trainable parameters of a policy loss's actor."""
    return [p for p in loss.actor_network_params.values(True, True) if p.requires_grad]


def check_policy_losses(name: str, surrogate, divergence) -> list[torch.nn.Parameter]:
    """The actor's parameters, after checking that ``surrogate`` and ``divergence`` are a
    :class:`SurrogateLoss` and a :class:`ConditionalDivergenceLoss` of one actor (a clear
    error naming ``name`` otherwise)."""
    if not isinstance(surrogate, SurrogateLoss):
        raise TypeError(f"{name}: surrogate must be a SurrogateLoss, "
                        f"got {type(surrogate).__name__}")
    if not isinstance(divergence, ConditionalDivergenceLoss):
        raise TypeError(f"{name}: divergence must be a ConditionalDivergenceLoss, "
                        f"got {type(divergence).__name__}")
    params = actor_parameters(surrogate)
    if {id(p) for p in params} != {id(p) for p in actor_parameters(divergence)}:
        raise ValueError("surrogate and divergence must be losses of the same actor")
    return params


def minibatches(batch: TensorDictBase, size: int | None, generator: torch.Generator):
    """The flattened batch in shuffled minibatches of ``size`` rows (all of it if None)."""
    flat = batch.reshape(-1)
    if size is None or size >= flat.numel():
        yield flat
        return
    order = torch.randperm(flat.numel(), generator=generator)
    for start in range(0, flat.numel(), size):
        yield flat[order[start : start + size]]


class PolicyUpdate:
    """Base of the update objects: counts steps, holds the settings (``config``, a
    dataclass), an optional inner torch optimizer and an RNG, and saves their state."""

    mode: str

    def __init__(self, config, params: Sequence[torch.nn.Parameter],
                 optimizer: torch.optim.Optimizer | None = None, seed: int = 0) -> None:
        self.config = config
        self._params = list(params)
        self.optimizer = optimizer
        self.iteration = 0
        self._generator = torch.Generator().manual_seed(int(seed))

    def _step(self, batch: TensorDictBase) -> TensorDict:
        raise NotImplementedError

    def step(self, batch: TensorDictBase) -> TensorDict:
        """Take one step from the batch; return detached diagnostics."""
        info = self._step(batch)
        self.iteration += 1
        info["iteration"] = torch.tensor(self.iteration)
        return info

    def parameters(self) -> Sequence[torch.nn.Parameter]:
        """The actor's parameters this update moves."""
        return list(self._params)

    def state_dict(self) -> dict:
        """Mode, iteration count, the inner optimizer's state and the RNG; the settings
        too (``config``), for the record: :meth:`load_state_dict` keeps the constructor's."""
        return {
            "mode": self.mode,
            "config": asdict(self.config),
            "iteration": self.iteration,
            "optimizer": copy.deepcopy(self.optimizer.state_dict())
            if self.optimizer is not None
            else None,
            "generator": self._generator.get_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        """Take the state (iteration, inner optimizer moments, RNG); keep this object's
        settings, so a resumed run uses the new run's."""
        if state["mode"] != self.mode:
            raise ValueError(f"state_dict is for mode {state['mode']!r}, not {self.mode!r}")
        self.iteration = int(state["iteration"])
        if state["optimizer"] is not None and self.optimizer is not None:
            load_optimizer_state(self.optimizer, state["optimizer"])
        self._generator.set_state(state["generator"])
