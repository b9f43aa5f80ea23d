r"""Policy and value networks for the recipes, built from an env's specs.

* :func:`make_actor` — a TorchRL ``ProbabilisticActor``: a softmax policy for discrete
  actions (``OneHotCategorical`` for one-hot action specs, ``Categorical`` for index
  specs) or a diagonal Gaussian for continuous ones, with a learned state-independent
  log-std (``scale="state_independent"``, the default) or a scale the MLP outputs beside
  the mean (``scale="state_dependent"``: σ(s) = softplus(h(s) + b) with b set so that σ
  starts at ``exp(initial_log_std)``).
  ``hidden=(64,)`` on 64×64 frames is the report's policy (§4.2.3): one 64-unit layer and
  a softmax, 262,468 parameters on Breakout. The report does not name the activation; we
  use tanh by default (``activation=`` changes it).
* :func:`make_critic` — a ``ValueOperator`` MLP writing ``state_value``.

Example:
    >>> from torchrl.data import OneHot
    >>> actor = make_actor(64 * 64, OneHot(4), hidden=(64,))
    >>> sum(p.numel() for p in actor.parameters())
    262468
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from tensordict.nn import AddStateIndependentNormalScale, NormalParamExtractor, TensorDictModule
from torchrl.data import Binary, Categorical, MultiCategorical, MultiOneHot, OneHot, TensorSpec
from torchrl.modules import (
    MLP,
    IndependentNormal,
    OneHotCategorical,
    ProbabilisticActor,
    ValueOperator,
)

__all__ = ["make_actor", "make_critic", "ACTIVATIONS", "SCALES"]

ACTIVATIONS = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU, "elu": torch.nn.ELU}
"""``model.activation`` settings: the hidden layers' nonlinearity by name."""


SCALES = ("state_independent", "state_dependent")
"""``model.scale`` settings: how a Gaussian policy's standard deviation is parametrized."""


def _activation(name: str) -> type[torch.nn.Module]:
    if name not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {name!r}")
    return ACTIVATIONS[name]


def make_actor(
    obs_dim: int,
    action_spec: TensorSpec,
    hidden: Sequence[int] = (64, 64),
    activation: str = "tanh",
    initial_log_std: float = 0.0,
    in_key: str = "observation",
    policy: str = "auto",
    scale: str = "state_independent",
) -> ProbabilisticActor:
    """A stochastic policy for ``action_spec`` (one-hot, index, or continuous box).

    ``policy`` is ``"auto"`` (from the spec), ``"categorical"`` or ``"gaussian"``; a
    policy that cannot serve the spec raises ``ValueError``. ``scale`` (one of
    :data:`SCALES`) parametrizes a Gaussian's standard deviation; discrete policies
    ignore it.
    """
    if scale not in SCALES:
        raise ValueError(f"scale must be one of {list(SCALES)}, got {scale!r}")
    act = _activation(activation)
    if isinstance(action_spec, (MultiOneHot, MultiCategorical, Binary)):
        raise ValueError(f"no policy for the action spec {type(action_spec).__name__}: "
                         "make_actor serves one discrete action (OneHot, Categorical) or a "
                         "continuous box")
    discrete = isinstance(action_spec, (OneHot, Categorical))
    if policy not in ("auto", "categorical", "gaussian"):
        raise ValueError(f"policy must be auto, categorical or gaussian, got {policy!r}")
    if policy == "categorical" and not discrete:
        raise ValueError(
            f"a categorical policy cannot serve the continuous action spec "
            f"{type(action_spec).__name__}{tuple(action_spec.shape)}"
        )
    if policy == "gaussian" and discrete:
        raise ValueError(
            f"a gaussian policy cannot serve the discrete action spec "
            f"{type(action_spec).__name__}(n={action_spec.space.n})"
        )
    if discrete:
        n = action_spec.space.n
        net = MLP(in_features=obs_dim, out_features=n, num_cells=list(hidden),
                  activation_class=act)
        one_hot = isinstance(action_spec, OneHot)
        dist = OneHotCategorical if one_hot else torch.distributions.Categorical
        return ProbabilisticActor(
            TensorDictModule(net, [in_key], ["logits"]),
            in_keys=["logits"], distribution_class=dist, return_log_prob=True,
            spec=action_spec,
        )
    if not action_spec.dtype.is_floating_point:
        raise ValueError(f"no policy for the action spec {type(action_spec).__name__}")
    action_dim = action_spec.shape[-1]
    if scale == "state_dependent":
        # the MLP writes (loc, h) per action dimension; tensordict's NormalParamExtractor
        # maps h to softplus(h + b), b chosen so that h = 0 gives σ = exp(initial_log_std)
        sigma0 = math.exp(float(initial_log_std))
        net = torch.nn.Sequential(
            MLP(in_features=obs_dim, out_features=2 * action_dim, num_cells=list(hidden),
                activation_class=act),
            NormalParamExtractor(scale_mapping=f"biased_softplus_{sigma0}", scale_lb=1e-4),
        )
    else:
        net = torch.nn.Sequential(
            MLP(in_features=obs_dim, out_features=action_dim, num_cells=list(hidden),
                activation_class=act),
            # tensordict's own loc ↦ (loc, exp(log σ)), one learned log σ per action
            # dimension (σ floored at 1e-4)
            AddStateIndependentNormalScale(action_dim, init_value=float(initial_log_std)),
        )
    return ProbabilisticActor(
        TensorDictModule(net, [in_key], ["loc", "scale"]),
        in_keys=["loc", "scale"], distribution_class=IndependentNormal, return_log_prob=True,
        spec=action_spec,
    )


def make_critic(
    obs_dim: int,
    hidden: Sequence[int] = (64, 64),
    activation: str = "tanh",
    in_key: str = "observation",
) -> ValueOperator:
    """V(s): an MLP writing ``state_value``."""
    net = MLP(in_features=obs_dim, out_features=1, num_cells=list(hidden),
              activation_class=_activation(activation))
    return ValueOperator(net, in_keys=[in_key])
