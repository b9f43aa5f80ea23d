r"""Mirror descent on a TorchRL policy (the report's eq. 24): μ_{k+1} = argmax ρ(μ) − D(μ‖μ_k)/η.

Three ways to take the step from a batch collected by π_k, one class each, one algorithm
each, all behind the protocol of :class:`~torchrl_mirror.optim.update.PolicyUpdate`
(``step(batch)``, ``parameters()``, ``state_dict()``, ``load_state_dict()``):

* :class:`~torchrl_mirror.optim.TrustRegion` — TRPO (eq. 42): maximise the surrogate
  subject to Ê KL ≤ δ (natural gradient, β = √(2δ / sᵀFs), backtracking line search).
* :class:`~torchrl_mirror.optim.Proximal` — MDPO: minibatch steps on −surrogate + D/η.
* :class:`~torchrl_mirror.optim.ClosedForm` — REPS (eq. 32): the REPS dual, then a
  weighted maximum-likelihood fit of the actor.

:func:`MirrorDescent` builds one of them from ``mode=``, the losses at hand and the
mode's settings.

Example:
    >>> import torch
    >>> from tensordict.nn import TensorDictModule
    >>> from torchrl.modules import ProbabilisticActor
    >>> from torchrl_mirror.objectives import ConditionalDivergenceLoss, SurrogateLoss
    >>> actor = ProbabilisticActor(
    ...     TensorDictModule(torch.nn.Linear(4, 3), ["observation"], ["logits"]),
    ...     in_keys=["logits"], distribution_class=torch.distributions.Categorical)
    >>> surrogate, divergence = SurrogateLoss(actor), ConditionalDivergenceLoss(actor)
    >>> [type(MirrorDescent(surrogate, divergence, mode=m)).__name__
    ...  for m in ("trust_region", "proximal")]
    ['TrustRegion', 'Proximal']
"""

from __future__ import annotations

import torch

from torchrl_mirror.objectives import (
    ConditionalDivergenceLoss,
    REPSDualLoss,
    SurrogateLoss,
)
from torchrl_mirror.optim.closed_form import ClosedForm
from torchrl_mirror.optim.proximal import Proximal
from torchrl_mirror.optim.trust_region import TrustRegion
from torchrl_mirror.optim.update import PolicyUpdate

__all__ = ["MirrorDescent", "MODES"]

MODES = ("trust_region", "proximal", "closed_form")
"""The updates :func:`MirrorDescent` builds: :class:`TrustRegion` (TRPO),
:class:`Proximal` (MDPO) and :class:`ClosedForm` (REPS)."""


def MirrorDescent(
    surrogate: SurrogateLoss,
    divergence: ConditionalDivergenceLoss | None = None,
    *,
    mode: str = "trust_region",
    dual: REPSDualLoss | None = None,
    optimizer: torch.optim.Optimizer | None = None,
    **settings,
) -> PolicyUpdate:
    """The mirror-descent update of ``mode``, built from the losses (a thin factory).

    Args:
        surrogate: :class:`SurrogateLoss` of the actor (trust_region, proximal; for
            closed_form it supplies the actor and the action key).
        divergence: :class:`ConditionalDivergenceLoss` of the same actor (trust_region:
            the KL that is bounded; proximal: the penalty).
        mode: ``"trust_region"`` (:class:`TrustRegion`), ``"proximal"``
            (:class:`Proximal`) or ``"closed_form"`` (:class:`ClosedForm`).
        dual: :class:`REPSDualLoss` (closed_form only).
        optimizer: a torch optimizer over the actor's parameters (proximal, closed_form's
            fit); Adam with the mode's learning rate by default.
        **settings: the mode's settings (:class:`TrustRegionSettings`,
            :class:`ProximalSettings`, :class:`ClosedFormSettings`); an unknown name
            raises ``TypeError``.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if mode in ("trust_region", "proximal") and divergence is None:
        raise ValueError(f"mode={mode!r} needs a ConditionalDivergenceLoss (divergence=)")
    if mode == "trust_region":
        if optimizer is not None:
            raise TypeError("mode='trust_region' takes no optimizer (it steps by CG)")
        return TrustRegion(surrogate, divergence, **settings)
    if mode == "proximal":
        return Proximal(surrogate, divergence, optimizer=optimizer, **settings)
    if dual is None:
        raise ValueError("mode='closed_form' needs a REPSDualLoss (dual=)")
    return ClosedForm(surrogate.actor_network, dual, action_key=surrogate.tensor_keys.action,
                      optimizer=optimizer, **settings)
