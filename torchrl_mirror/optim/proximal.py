r"""MDPO's proximal step: mirror descent with D_C as a penalty.

``epochs`` passes of minibatch steps of a torch optimizer (Adam by default) on
−surrogate + coeff · D, with coeff = 1/η the divergence loss's own coefficient. With exact
advantages for every action (``advantage_per_action``) it converges to the exact
linearized mirror-descent step π ∝ π_k exp(η A^{π_k}) (the report's eq. 36).

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tensordict.nn import TensorDictModule
    >>> from torchrl.modules import ProbabilisticActor
    >>> from torchrl_mirror.objectives import ConditionalDivergenceLoss, SurrogateLoss
    >>> _ = torch.manual_seed(0)
    >>> layer = torch.nn.Linear(4, 3)
    >>> _ = torch.nn.init.zeros_(layer.weight), torch.nn.init.zeros_(layer.bias)
    >>> actor = ProbabilisticActor(  # uniform, as the behaviour policy whose logits are 0
    ...     TensorDictModule(layer, ["observation"], ["logits"]),
    ...     in_keys=["logits"], distribution_class=torch.distributions.Categorical)
    >>> batch = TensorDict({"observation": torch.randn(64, 4), "logits": torch.zeros(64, 3),
    ...                     "advantage_per_action": torch.randn(64, 3)}, [64])
    >>> mdpo = Proximal(SurrogateLoss(actor), ConditionalDivergenceLoss(actor, coeff=2.0),
    ...                 epochs=3, lr=1e-2)
    >>> float(mdpo.step(batch)["actual_improvement"]) > 0
    True
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase

from torchrl_mirror.objectives import ConditionalDivergenceLoss, SurrogateLoss
from torchrl_mirror.objectives.common import (
    check_positive,
    check_positive_int,
    shared_current_dist,
)
from torchrl_mirror.optim.update import PolicyUpdate, check_policy_losses, minibatches

__all__ = ["Proximal", "ProximalSettings"]


@dataclass
class ProximalSettings:
    """The proximal step's settings.

    Args:
        lr: learning rate of the default Adam optimizer.
        epochs: passes over the batch (MDPO: m = 10 steps per iteration).
        minibatch_size: rows per minibatch (``None``: the whole batch).
        seed: seed of the minibatch shuffling.
    """

    lr: float = 3e-4
    epochs: int = 10
    minibatch_size: int | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        self.lr = check_positive("lr", self.lr)
        self.epochs = check_positive_int("epochs", self.epochs)
        if self.minibatch_size is not None:
            self.minibatch_size = check_positive_int("minibatch_size", self.minibatch_size)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"seed must be an integer, got {self.seed!r}")


class Proximal(PolicyUpdate):
    """MDPO's step on the actor of ``surrogate`` and ``divergence`` (the same actor).

    Args:
        surrogate: :class:`~torchrl_mirror.objectives.SurrogateLoss`.
        divergence: :class:`~torchrl_mirror.objectives.ConditionalDivergenceLoss`, the
            penalty, weighted by its ``coeff`` = 1/η.
        optimizer: a torch optimizer over the actor's parameters (Adam with ``lr`` by
            default).
        **settings: the fields of :class:`ProximalSettings`.

    Diagnostics: ``loss``, ``kl``, ``surrogate_before``, ``surrogate_after``,
    ``actual_improvement``, ``iteration``.
    """

    mode = "proximal"

    def __init__(self, surrogate: SurrogateLoss, divergence: ConditionalDivergenceLoss, *,
                 optimizer: torch.optim.Optimizer | None = None, **settings) -> None:
        params = check_policy_losses("Proximal", surrogate, divergence)
        config = ProximalSettings(**settings)
        super().__init__(config, params, optimizer or torch.optim.Adam(params, lr=config.lr),
                         seed=config.seed)
        self.surrogate, self.divergence = surrogate, divergence

    def _step(self, batch: TensorDictBase) -> TensorDict:
        # GAE once, on whole trajectories, before the batch is shuffled into minibatches
        batch = self.surrogate.with_advantage(batch)
        with torch.no_grad():
            before = self.surrogate.per_example(batch)[0].mean().item()
        last = torch.tensor(float("nan"))
        for _ in range(self.config.epochs):
            for minibatch in minibatches(batch, self.config.minibatch_size, self._generator):
                with shared_current_dist():  # one actor forward for both terms
                    loss = (
                        self.surrogate(minibatch)["loss_surrogate"]
                        + self.divergence(minibatch)["loss_conditional_divergence"]
                    )
                if not torch.isfinite(loss):
                    raise FloatingPointError(
                        "MirrorDescent(proximal): the loss became non-finite; lower lr"
                    )
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                last = loss.detach()
        with torch.no_grad():
            after = self.surrogate.per_example(batch)[0].mean().item()
            kl = self.divergence.divergence(batch).mean().item()
        return TensorDict(
            {
                "loss": last,
                "kl": torch.tensor(kl),
                "surrogate_before": torch.tensor(before),
                "surrogate_after": torch.tensor(after),
                "actual_improvement": torch.tensor(after - before),
            },
            batch_size=[],
        )
