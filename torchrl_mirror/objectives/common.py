"""Plumbing shared by the policy LossModules: checks, reductions, distributions."""

from __future__ import annotations

import contextlib
import contextvars
import math
import numbers
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import ProbabilisticTensorDictModule, TensorDictModule
from tensordict.utils import NestedKey, unravel_key
from torch import distributions as D
from torchrl.data import (
    Binary,
    Categorical,
    Composite,
    MultiCategorical,
    MultiOneHot,
    OneHot,
    TensorSpec,
)
from torchrl.objectives import LossModule

__all__ = [
    "REDUCTIONS",
    "check_positive",
    "check_positive_int",
    "check_non_negative",
    "check_reduction",
    "reduce",
    "distribution_class_of",
    "check_actor_matches_action_spec",
    "KeyedLossModule",
    "PolicyLossModule",
    "ActionKeys",
    "shared_current_dist",
]

REDUCTIONS = ("mean", "sum", "none")

# id(tensordict) -> (tensordict, π_θ on it), while a shared_current_dist() block runs
_SHARED_DISTS: contextvars.ContextVar[dict | None] = contextvars.ContextVar(
    "torchrl_mirror_shared_dists", default=None)


@contextlib.contextmanager
def shared_current_dist():
    """Within this block, policy losses called on the same tensordict share one actor
    forward: the first ``current_dist(td)`` runs the actor, later calls on that ``td``
    (the same object) get its distribution, with its autograd graph.

    Use it where several losses of one actor (with the same parameters) are summed into
    one objective, as :class:`~torchrl_mirror.optim.Proximal` does with the surrogate and
    the divergence: one forward and one backward through the network instead of two.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_mirror.models import make_actor
        >>> from torchrl_mirror.objectives import ConditionalDivergenceLoss, SurrogateLoss
        >>> from torchrl.data import OneHot
        >>> actor = make_actor(4, OneHot(2), [8], "tanh")
        >>> td = actor(TensorDict({"observation": torch.randn(5, 4)}, [5]))
        >>> surrogate, kl = SurrogateLoss(actor), ConditionalDivergenceLoss(actor)
        >>> with shared_current_dist():
        ...     same = surrogate.current_dist(td) is kl.current_dist(td)
        >>> same, surrogate.current_dist(td) is kl.current_dist(td)
        (True, False)
    """
    token = _SHARED_DISTS.set({})
    try:
        yield
    finally:
        _SHARED_DISTS.reset(token)
_DISCRETE_SPECS = (Categorical, OneHot, MultiOneHot, MultiCategorical, Binary)


def check_positive(name: str, value: float | torch.Tensor) -> float:
    """Return ``value`` as a float, raising ``ValueError`` naming ``name`` unless it is a
    number > 0 (a string, a bool or ``None`` is refused, not converted)."""
    if isinstance(value, (str, bool)) or value is None:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    number = float(value)
    if not (number > 0 and math.isfinite(number)):
        raise ValueError(f"{name} must be a positive finite number, got {value}")
    return number


def check_positive_int(name: str, value) -> int:
    """Return ``value``, raising ``ValueError`` naming ``name`` unless it is an integer ≥ 1
    (``2.5``, ``True`` and ``"3"`` are refused; a NumPy integer is taken as a Python one)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{name} must be an integer ≥ 1, got {value!r}")
    return int(value)


def check_non_negative(name: str, value) -> float:
    """Return ``value`` as a float, raising ``ValueError`` naming ``name`` unless it is a
    finite number ≥ 0."""
    if isinstance(value, (str, bool)) or value is None or not (
            float(value) >= 0 and math.isfinite(float(value))):
        raise ValueError(f"{name} must be a finite number ≥ 0, got {value!r}")
    return float(value)


def check_reduction(reduction: str) -> str:
    if reduction not in REDUCTIONS:
        raise ValueError(f"reduction must be one of {REDUCTIONS}, got {reduction!r}")
    return reduction


def reduce(values: torch.Tensor, reduction: str) -> torch.Tensor:
    """Mean, sum or no reduction of per-example values."""
    if reduction == "mean":
        return values.mean()
    if reduction == "sum":
        return values.sum()
    return values


def distribution_class_of(actor: TensorDictModule) -> type | None:
    """The distribution class of the ProbabilisticTensorDictModule inside ``actor``."""
    for module in actor.modules():
        if isinstance(module, ProbabilisticTensorDictModule):
            cls = module.distribution_class
            return getattr(cls, "func", cls)  # functools.partial
    return None


def _is_discrete_class(cls: type | None) -> bool:
    return isinstance(cls, type) and issubclass(cls, (D.Categorical, D.OneHotCategorical))


def check_actor_matches_action_spec(
    actor: TensorDictModule, action_spec: TensorSpec | None, loss_name: str
) -> None:
    """Raise ``ValueError`` when the actor's distribution cannot serve the action spec."""
    if action_spec is None:
        spec = getattr(actor, "spec", None)
        if isinstance(spec, Composite) and "action" in spec:
            action_spec = spec["action"]
        elif isinstance(spec, TensorSpec) and not isinstance(spec, Composite):
            action_spec = spec
    if action_spec is None:
        return
    cls = distribution_class_of(actor)
    if cls is None:
        raise ValueError(f"{loss_name}: the actor has no ProbabilisticTensorDictModule")
    spec_discrete = isinstance(action_spec, _DISCRETE_SPECS)
    if spec_discrete and not _is_discrete_class(cls):
        raise ValueError(
            f"{loss_name}: the actor's distribution {cls.__name__} is continuous but the "
            f"action spec is discrete ({type(action_spec).__name__}); use a Categorical or "
            "OneHotCategorical actor"
        )
    if not spec_discrete and _is_discrete_class(cls):
        raise ValueError(
            f"{loss_name}: the actor's distribution {cls.__name__} is discrete but the "
            f"action spec is continuous ({type(action_spec).__name__}); use a Normal, "
            "TanhNormal or IndependentNormal actor"
        )


@dataclass
class ActionKeys:
    """Keys read from the batch by losses that need only the actor's inputs.

    Attributes:
        action: unused by the analytic entropy / KL; kept for ``set_keys`` symmetry.
    """

    action: NestedKey = "action"


def unique_keys(keys) -> list[NestedKey]:
    """``keys`` without repeats, in first-seen order, nested keys unravelled."""
    out: list[NestedKey] = []
    for key in keys:
        key = unravel_key(key)
        if key not in out:
            out.append(key)
    return out


class KeyedLossModule(LossModule):
    """The key bookkeeping every loss of the package shares, as TorchRL's losses do it.

    * ``in_keys``: every entry ``forward`` reads, derived from the networks and
      ``tensor_keys`` by :meth:`_default_in_keys` (so ``loss(batch.select(*loss.in_keys))``
      works); settable, and re-derived after :meth:`set_keys`.
    * ``out_keys``: ``OUTPUTS``, the keys ``forward`` writes in order; settable, so
      tensordict's ``select_out_keys`` / ``reset_out_keys`` work.
    * :meth:`_outputs` builds ``forward``'s TensorDict in ``OUTPUTS`` order.
    """

    OUTPUTS: tuple[str, ...] = ()  # forward's keys, in order; out_keys derives from it
    _in_keys_set: list[NestedKey] | None = None
    _out_keys_set: list[NestedKey] | None = None

    def _default_in_keys(self) -> list[NestedKey]:
        raise NotImplementedError

    @property
    def in_keys(self) -> list[NestedKey]:
        if self._in_keys_set is not None:
            return list(self._in_keys_set)
        return unique_keys(self._default_in_keys())

    @in_keys.setter
    def in_keys(self, values) -> None:
        self._in_keys_set = None if values is None else unique_keys(values)

    @property
    def out_keys(self) -> list[NestedKey]:
        return list(self.OUTPUTS) if self._out_keys_set is None else list(self._out_keys_set)

    @out_keys.setter
    def out_keys(self, values) -> None:
        self._out_keys_set = None if values is None else unique_keys(values)

    def _set_in_keys(self) -> None:
        """TorchRL calls this after keys change: re-derive ``in_keys``."""
        self._in_keys_set = None

    def _outputs(self, values: dict) -> TensorDict:
        """The output TensorDict, in OUTPUTS order; a missing key is a KeyError."""
        return TensorDict({k: values[k] for k in self.OUTPUTS}, batch_size=[])


class PolicyLossModule(KeyedLossModule):
    """Base for losses of a TorchRL ``ProbabilisticActor``.

    Holds the actor functionally (``actor_network_params``, TorchRL's convention) and
    rebuilds the current and the behaviour distributions of a batch.
    """

    actor_network: TensorDictModule
    actor_network_params: TensorDictParams
    target_actor_network_params: TensorDictParams

    def _default_in_keys(self) -> list[NestedKey]:
        return list(self.actor_network.in_keys)

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        """No value estimator by default (losses that have one override this)."""
        self._set_in_keys()

    def behaviour_keys(self) -> list[NestedKey]:
        """The distribution parameters of the behaviour policy the batch must carry (the
        actor's ``ProbabilisticTensorDictModule`` in_keys, e.g. ``logits`` or
        ``loc``/``scale``)."""
        return list(self._prob_module().in_keys)

    def _prob_module(self) -> ProbabilisticTensorDictModule:
        return next(
            m for m in self.actor_network.modules() if isinstance(m, ProbabilisticTensorDictModule)
        )

    def _init_actor(self, actor_network: TensorDictModule, action_spec: TensorSpec | None):
        if not isinstance(actor_network, TensorDictModule):
            raise TypeError(
                f"{type(self).__name__}: actor_network must be a TensorDictModule "
                f"(a TorchRL ProbabilisticActor), got {type(actor_network).__name__}"
            )
        if distribution_class_of(actor_network) is None:
            raise ValueError(f"{type(self).__name__}: the actor has no "
                             "ProbabilisticTensorDictModule (use a TorchRL ProbabilisticActor)")
        check_actor_matches_action_spec(actor_network, action_spec, type(self).__name__)
        self.convert_to_functional(actor_network, "actor_network")

    def _actor_context(self):
        return (
            self.actor_network_params.to_module(self.actor_network)
            if self.actor_network_params is not None
            else contextlib.nullcontext()
        )

    def _require(self, tensordict: TensorDictBase, key, what: str) -> torch.Tensor:
        value = tensordict.get(key, None)
        if value is None:
            raise KeyError(
                f"{type(self).__name__}: the batch has no {key!r} ({what}); "
                f"set another key with .set_keys(...)"
            )
        return value

    @staticmethod
    def per_state(values: torch.Tensor, tensordict: TensorDictBase) -> torch.Tensor:
        """Sum the action dimensions a factorised distribution (a plain ``Normal`` over a
        vector action) leaves beyond the batch: one value per state."""
        extra = values.ndim - tensordict.batch_dims
        return values.sum(tuple(range(-extra, 0))) if extra > 0 else values

    def current_dist(self, tensordict: TensorDictBase) -> D.Distribution:
        """π_θ(·|s) on the batch's observations (stored parameters are not used)."""
        missing = [k for k in self.actor_network.in_keys if k not in tensordict.keys(True)]
        if missing:
            raise KeyError(
                f"{type(self).__name__}: the batch has no actor input {missing[0]!r}; "
                f"the actor reads {self.actor_network.in_keys}"
            )
        shared = _SHARED_DISTS.get()
        if shared is not None and id(tensordict) in shared:
            return shared[id(tensordict)][1]
        inputs = tensordict.select(*self.actor_network.in_keys, strict=False).copy()
        with self._actor_context():
            dist = self.actor_network.get_dist(inputs)
        if shared is not None:  # keep the tensordict alive, so its id stays its own
            shared[id(tensordict)] = (tensordict, dist)
        return dist

    def behaviour_dist(self, tensordict: TensorDictBase) -> D.Distribution:
        """q(·|s): the policy that collected the batch, rebuilt from the distribution
        parameters the collector stored in it (e.g. ``logits`` or ``loc``/``scale``)."""
        keys = self.behaviour_keys()
        missing = [k for k in keys if k not in tensordict.keys(True)]
        if missing:
            raise KeyError(
                f"{type(self).__name__}: the batch has no stored distribution parameter "
                f"{missing[0]!r} of the behaviour policy; collect with an actor that writes "
                f"{keys} into the batch"
            )
        with torch.no_grad():
            # detached: the stored parameters are data, even in a batch gathered with
            # gradients on (env.rollout(actor) outside torch.no_grad())
            return self.actor_network.build_dist_from_params(tensordict.select(*keys).detach())
