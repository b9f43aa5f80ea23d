r"""Dual averaging on a TorchRL policy (report eqs. 25–27) with the conditional entropy R_C.

μ_{k+1} = argmax_{μ∈Δ} ρ(μ) − R_C(μ)/η_k. Two modes:

* ``"a3c"`` — A3C (eq. 20): one gradient step per batch on the surrogate plus the entropy
  bonus with a constant coefficient β, i.e. approximate DA with η = 1/β and the old ν.
  Neu et al. note that this need not converge.
* ``"fix"`` — Neu et al.'s fix (eq. 38): solve each regularized subproblem with
  ``inner_steps`` gradient steps, with a growing η_k (the entropy coefficient is set to
  1/η_k explicitly at the start of step k, from a
  :class:`~torchrl_mirror.exact.StepSizeSchedule`).

For the subproblem's fixed point to be the regularized optimum, the advantages must be
those of the regularized reward r − (1/η) log π (soft advantages): the entropy of the
future states' policies enters the value, not only the current state's.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tensordict.nn import TensorDictModule
    >>> from torchrl.modules import ProbabilisticActor
    >>> from torchrl_mirror.exact import StepSizeSchedule
    >>> from torchrl_mirror.objectives import ConditionalEntropyLoss, SurrogateLoss
    >>> actor = ProbabilisticActor(
    ...     TensorDictModule(torch.nn.Linear(4, 3), ["observation"], ["logits"]),
    ...     in_keys=["logits"], distribution_class=torch.distributions.Categorical,
    ...     return_log_prob=True)
    >>> da = DualAveraging(SurrogateLoss(actor), ConditionalEntropyLoss(actor), mode="fix",
    ...                    schedule=StepSizeSchedule("linear", 1.0), inner_steps=5)
    >>> batch = TensorDict({"observation": torch.randn(8, 4), "logits": torch.zeros(8, 3),
    ...                     "advantage_per_action": torch.randn(8, 3)}, [8])
    >>> float(da.step(batch)["entropy_coeff"])   # 1/η_1
    1.0
"""

from __future__ import annotations

import copy

import torch
from tensordict import TensorDict, TensorDictBase

from torchrl_mirror.exact.schedules import StepSizeSchedule
from torchrl_mirror.objectives import ConditionalEntropyLoss, SurrogateLoss
from torchrl_mirror.objectives.common import check_positive, check_positive_int
from torchrl_mirror.optim.state import load_optimizer_state

__all__ = ["DualAveraging", "DA_MODES"]

DA_MODES = ("a3c", "fix")


class DualAveraging:
    """Dual averaging with R_C on a TorchRL actor.

    Args:
        surrogate: :class:`SurrogateLoss` of the actor.
        entropy: :class:`ConditionalEntropyLoss` of the same actor; its ``coeff`` is β
            (a3c) or is set to 1/η_k each step (fix).
        mode: ``"a3c"`` or ``"fix"``.
        schedule: η_k for ``fix`` (default: linear, η_k = k).
        inner_steps: gradient steps per subproblem for ``fix`` (a3c takes one).
        optimizer: a torch optimizer over the actor's parameters; RMSProp (α = 0.99, as
            in A3C) with ``lr`` by default.
        lr: learning rate of the default optimizer.
        max_grad_norm: clip the gradient's global norm to this before each step
            (``None``: no clipping).
    """

    def __init__(
        self,
        surrogate: SurrogateLoss,
        entropy: ConditionalEntropyLoss,
        *,
        mode: str = "a3c",
        schedule: StepSizeSchedule | None = None,
        inner_steps: int = 50,
        optimizer: torch.optim.Optimizer | None = None,
        lr: float = 7e-4,
        max_grad_norm: float | None = None,
    ) -> None:
        if mode not in DA_MODES:
            raise ValueError(f"mode must be one of {DA_MODES}, got {mode!r}")
        if not isinstance(surrogate, SurrogateLoss):
            raise TypeError("DualAveraging: surrogate must be a SurrogateLoss, got "
                            f"{type(surrogate).__name__}")
        if not isinstance(entropy, ConditionalEntropyLoss):
            raise TypeError("DualAveraging: entropy must be a ConditionalEntropyLoss, got "
                            f"{type(entropy).__name__}")
        params = [p for p in surrogate.actor_network_params.values(True, True) if p.requires_grad]
        if {id(p) for p in params} != {
            id(p) for p in entropy.actor_network_params.values(True, True) if p.requires_grad
        }:
            raise ValueError("surrogate and entropy must be losses of the same actor")
        self.mode = mode
        self.surrogate, self.entropy = surrogate, entropy
        self.schedule = schedule or StepSizeSchedule("linear", 1.0)
        self.inner_steps = check_positive_int("inner_steps", inner_steps)
        self.optimizer = optimizer or torch.optim.RMSprop(
            params, lr=check_positive("lr", lr), alpha=0.99, eps=1e-5
        )
        self.params = params
        self.max_grad_norm = (None if max_grad_norm is None
                              else check_positive("max_grad_norm", max_grad_norm))
        self.iteration = 0

    def step(self, batch: TensorDictBase, step: int | None = None) -> TensorDict:
        """The dual-averaging step k from the batch; returns detached diagnostics.

        ``step`` is k, the global step count this update is (η_k = ``schedule(k)``):
        asynchronous workers that share one policy pass the count they share. ``None``
        takes this object's own next count, ``iteration + 1``.
        """
        if step is not None:
            check_positive_int("step", step)
        self.iteration = self.iteration + 1 if step is None else step
        if self.mode == "fix":
            self.entropy.coeff.fill_(1.0 / self.schedule(self.iteration))
        steps = 1 if self.mode == "a3c" else self.inner_steps
        batch = self.surrogate.with_advantage(batch)  # once, not once per inner step
        for _ in range(steps):
            out_s, out_e = self.surrogate(batch), self.entropy(batch)
            loss = out_s["loss_surrogate"] + out_e["loss_conditional_entropy"]
            if not torch.isfinite(loss):
                raise FloatingPointError("DualAveraging: the loss became non-finite; lower lr")
            self.optimizer.zero_grad()
            loss.backward()
            if self.max_grad_norm is not None:
                torch.nn.utils.clip_grad_norm_(self.params, self.max_grad_norm)
            self.optimizer.step()
        return TensorDict(
            {
                "loss": loss.detach(),
                "surrogate": out_s["surrogate"],
                "policy_entropy": out_e["policy_entropy"],
                "entropy_coeff": self.entropy.coeff.detach().clone(),
                "iteration": torch.tensor(self.iteration),
            },
            batch_size=[],
        )

    def state_dict(self) -> dict:
        return {
            "mode": self.mode,
            "iteration": self.iteration,
            "entropy_coeff": self.entropy.coeff.item(),
            "optimizer": copy.deepcopy(self.optimizer.state_dict()),
        }

    def load_state_dict(self, state: dict) -> None:
        if state["mode"] != self.mode:
            raise ValueError(f"state_dict is for mode {state['mode']!r}, not {self.mode!r}")
        self.iteration = int(state["iteration"])
        # the entropy coefficient is a setting (a3c: β from the constructor) or follows
        # from the schedule and the iteration (fix: set at the start of every step), so
        # "entropy_coeff" in the state is a record, not restored
        load_optimizer_state(self.optimizer, state["optimizer"])
