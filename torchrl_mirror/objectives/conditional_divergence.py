r"""The conditional divergence D_C as a TorchRL LossModule (the TRPO / MDPO penalty).

D_C(μ‖μ') = Σ_x ν(x) KL(π(·|x) ‖ π'(·|x)) (report eq. 31), estimated on the batch's states
between the current policy π_θ and the behaviour policy π_old that collected the batch,
rebuilt from the distribution parameters stored in the batch:

* ``direction="forward"``: E_x KL(π_old ‖ π_θ) — the original TRPO constraint (eq. 42);
* ``direction="reverse"``: E_x KL(π_θ ‖ π_old) — the unified view's D_C (eqs. 33–35),
  also MDPO's penalty.

States are drawn from the behaviour ν_old, as in TRPO; the exact D_C weights by the new ν
(``torchrl_mirror.exact.D_C``). Since ν − ν_old is first order in the policy change and
the KL second order, the two differ at third order.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tensordict.nn import TensorDictModule
    >>> from torchrl.modules import ProbabilisticActor
    >>> actor = ProbabilisticActor(
    ...     TensorDictModule(torch.nn.Linear(3, 2), ["observation"], ["logits"]),
    ...     in_keys=["logits"], distribution_class=torch.distributions.Categorical)
    >>> batch = TensorDict({"observation": torch.randn(8, 3), "logits": torch.zeros(8, 2)}, [8])
    >>> out = ConditionalDivergenceLoss(actor, direction="reverse")(batch)
    >>> bool(out["conditional_divergence"] >= 0)
    True
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.data import TensorSpec

from torchrl_mirror.objectives.common import (
    ActionKeys,
    PolicyLossModule,
    check_positive,
    check_positive_int,
    check_reduction,
    reduce,
)
from torchrl_mirror.objectives.functional import kl_divergence

__all__ = ["ConditionalDivergenceLoss", "KL_DIRECTIONS"]

KL_DIRECTIONS = ("forward", "reverse")
"""``"forward"``: KL(π_old ‖ π_θ), TRPO's constraint; ``"reverse"``: KL(π_θ ‖ π_old),
the unified view's D_C."""


class ConditionalDivergenceLoss(PolicyLossModule):
    """coeff · Ê_x KL between π_θ and the batch's behaviour policy.

    Args:
        actor_network: a TorchRL ``ProbabilisticActor``.
        direction: ``"forward"`` KL(π_old‖π_θ) or ``"reverse"`` KL(π_θ‖π_old).
        coeff: the penalty weight 1/η > 0 (a schedulable buffer).
        samples: Monte-Carlo samples when the KL has no closed form.
        reduction: ``"mean"``, ``"sum"`` or ``"none"``.
        action_spec: checked against the actor's distribution (default: the actor's spec).

    Outputs: ``loss_conditional_divergence``, ``conditional_divergence`` (mean KL,
    detached), ``conditional_divergence_max`` (max over states, detached).
    """

    OUTPUTS = (
        "loss_conditional_divergence",
        "conditional_divergence",
        "conditional_divergence_max",
    )

    _AcceptedKeys = ActionKeys
    default_keys = ActionKeys
    tensor_keys: ActionKeys

    def __init__(
        self,
        actor_network: TensorDictModule,
        *,
        direction: str = "reverse",
        coeff: float = 1.0,
        samples: int = 1,
        reduction: str = "mean",
        action_spec: TensorSpec | None = None,
    ) -> None:
        super().__init__()
        if direction not in KL_DIRECTIONS:
            raise ValueError(f"direction must be one of {KL_DIRECTIONS}, got {direction!r}")
        check_positive("coeff", coeff)
        self.direction = direction
        self.reduction = check_reduction(reduction)
        self.samples = check_positive_int("samples", samples)
        self._init_actor(actor_network, action_spec)
        self.register_coeff_buffer("coeff", float(coeff))

    def _default_in_keys(self) -> list[NestedKey]:
        return [*self.actor_network.in_keys, *self.behaviour_keys()]

    def divergence(self, tensordict: TensorDictBase) -> torch.Tensor:
        """Per-state KL in the configured direction, differentiable in θ."""
        old = self.behaviour_dist(tensordict)
        new = self.current_dist(tensordict)
        if self.direction == "forward":
            kl = kl_divergence(old, new, self.samples)
        else:
            kl = kl_divergence(new, old, self.samples)
        return self.per_state(kl, tensordict)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        kl = self.divergence(tensordict)
        values = {
            "loss_conditional_divergence": reduce(self.coeff * kl, self.reduction),
            "conditional_divergence": kl.detach().mean(),
            "conditional_divergence_max": kl.detach().max(),
        }
        return self._outputs(values)
