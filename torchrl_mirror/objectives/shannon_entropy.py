r"""The Shannon regularizer R_S on a finite state space, as a TorchRL LossModule.

R_S(μ) = Σ μ log μ (report eq. 28). For μ = ν π it splits as
R_S(μ) = Σ_x ν(x) log ν(x) + R_C(μ): the negative entropy of the state distribution plus
the conditional term. From samples (x_i, ·) ∼ μ this module estimates the first term by
the plug-in state frequencies ν̂ (which needs a finite state space and the state index
in the batch) and the second by −mean_i H(π(·|x_i)). Only the conditional term depends
on θ through the policy's own output; ν depends on θ only through the dynamics, which a
batch does not differentiate.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tensordict.nn import TensorDictModule
    >>> from torchrl.modules import ProbabilisticActor
    >>> actor = ProbabilisticActor(
    ...     TensorDictModule(torch.nn.Linear(3, 2), ["observation"], ["logits"]),
    ...     in_keys=["logits"], distribution_class=torch.distributions.Categorical)
    >>> batch = TensorDict({"observation": torch.eye(3)[[0, 1, 2, 0]],
    ...                     "state": torch.tensor([0, 1, 2, 0])}, [4])
    >>> out = ShannonEntropyLoss(actor, n_states=3)(batch)
    >>> bool(out["shannon_regularizer"] <= out["conditional_term"])
    True
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.data import TensorSpec

from torchrl_mirror.objectives.common import PolicyLossModule, check_positive, check_positive_int
from torchrl_mirror.objectives.functional import entropy

__all__ = ["ShannonEntropyLoss"]


class ShannonEntropyLoss(PolicyLossModule):
    """coeff · R̂_S on a finite state space.

    Args:
        actor_network: a TorchRL ``ProbabilisticActor``.
        n_states: |X|, the size of the state space.
        coeff: weight > 0 (a schedulable buffer).
        samples: Monte-Carlo samples when the entropy has no closed form.
        action_spec: checked against the actor's distribution (default: the actor's spec).

    Outputs: ``loss_shannon_entropy`` (coeff · R̂_S), ``shannon_regularizer`` (R̂_S),
    ``conditional_term`` (R̂_C), ``state_entropy`` (H(ν̂)), all but the first
    detached.
    """

    OUTPUTS = (
        "loss_shannon_entropy",
        "shannon_regularizer",
        "conditional_term",
        "state_entropy",
    )

    @dataclass
    class _AcceptedKeys:
        """Keys read from the batch.

        Attributes:
            state: the long state index, in [0, n_states). Default ``"state"``.
        """

        state: NestedKey = "state"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys

    def __init__(
        self,
        actor_network: TensorDictModule,
        n_states: int,
        *,
        coeff: float = 1.0,
        samples: int = 1,
        action_spec: TensorSpec | None = None,
    ) -> None:
        super().__init__()
        check_positive("coeff", coeff)
        self.n_states = check_positive_int("n_states", n_states)
        self.samples = check_positive_int("samples", samples)
        self._init_actor(actor_network, action_spec)
        self.register_coeff_buffer("coeff", float(coeff))

    def _default_in_keys(self) -> list[NestedKey]:
        return [*self.actor_network.in_keys, self.tensor_keys.state]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        state = self._require(tensordict, self.tensor_keys.state, "the finite state index")
        state = state.reshape(-1).long()
        if state.numel() and (state.min() < 0 or state.max() >= self.n_states):
            raise ValueError(
                f"ShannonEntropyLoss: state index out of range [0, {self.n_states}): "
                f"min {state.min().item()}, max {state.max().item()}"
            )
        h = self.per_state(entropy(self.current_dist(tensordict), self.samples), tensordict)
        conditional = -h.mean()
        nu = torch.bincount(state, minlength=self.n_states).to(h.dtype) / state.numel()
        state_term = torch.xlogy(nu, nu).sum()
        shannon = state_term + conditional
        values = {
            "loss_shannon_entropy": self.coeff * shannon,
            "shannon_regularizer": shannon.detach(),
            "conditional_term": conditional.detach(),
            "state_entropy": -state_term,
        }
        return self._outputs(values)
