r"""The conditional-entropy regularizer R_C as a TorchRL LossModule.

R_C(μ) = Σ μ log π_μ = −E_{x∼ν}[H(π(·|x))] (report eq. 29). A3C maximises ρ − β R_C
(eqs. 19–20, 37), i.e. adds the entropy bonus β H; as a loss to minimise this module
returns ``loss_conditional_entropy = β · R̂_C = −β · mean_i H(π(·|x_i))``.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tensordict.nn import TensorDictModule
    >>> from torchrl.modules import ProbabilisticActor
    >>> actor = ProbabilisticActor(
    ...     TensorDictModule(torch.nn.Linear(3, 2), ["observation"], ["logits"]),
    ...     in_keys=["logits"], distribution_class=torch.distributions.Categorical)
    >>> loss = ConditionalEntropyLoss(actor, coeff=0.01)
    >>> out = loss(TensorDict({"observation": torch.randn(8, 3)}, [8]))
    >>> sorted(out.keys()) == sorted(loss.out_keys)
    True
    >>> bool(out["loss_conditional_entropy"] < 0)   # −β·H with H > 0
    True
"""

from __future__ import annotations

from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.data import TensorSpec

from torchrl_mirror.objectives.common import (
    ActionKeys,
    PolicyLossModule,
    check_positive,
    check_positive_int,
    check_reduction,
    reduce,
)
from torchrl_mirror.objectives.functional import entropy

__all__ = ["ConditionalEntropyLoss"]


class ConditionalEntropyLoss(PolicyLossModule):
    """β · R_C estimated on the batch's states.

    Args:
        actor_network: a TorchRL ``ProbabilisticActor``.
        coeff: β > 0, a schedulable buffer.
        samples: Monte-Carlo samples when the entropy has no closed form (TanhNormal).
        reduction: ``"mean"`` (default), ``"sum"`` or ``"none"`` (per state).
        action_spec: checked against the actor's distribution (default: the actor's spec).

    Outputs: ``loss_conditional_entropy`` (β R̂_C), ``policy_entropy`` (mean H, detached),
    ``conditional_regularizer`` (R̂_C, detached).
    """

    OUTPUTS = ("loss_conditional_entropy", "policy_entropy", "conditional_regularizer")

    _AcceptedKeys = ActionKeys
    default_keys = ActionKeys
    tensor_keys: ActionKeys

    def __init__(
        self,
        actor_network: TensorDictModule,
        *,
        coeff: float = 0.01,
        samples: int = 1,
        reduction: str = "mean",
        action_spec: TensorSpec | None = None,
    ) -> None:
        super().__init__()
        check_positive("coeff", coeff)
        self.reduction = check_reduction(reduction)
        self.samples = check_positive_int("samples", samples)
        self._init_actor(actor_network, action_spec)
        self.register_coeff_buffer("coeff", float(coeff))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        dist = self.current_dist(tensordict)
        h = self.per_state(entropy(dist, self.samples), tensordict)
        values = {
            "loss_conditional_entropy": reduce(-self.coeff * h, self.reduction),
            "policy_entropy": h.detach().mean(),
            "conditional_regularizer": -h.detach().mean(),
        }
        return self._outputs(values)
