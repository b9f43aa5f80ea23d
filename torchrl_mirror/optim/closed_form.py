r"""REPS's step (the report's eq. 32): mirror descent with D_S, in closed form.

Minimise the REPS dual ĝ(V, η_P) of a :class:`~torchrl_mirror.objectives.REPSDualLoss`
(L-BFGS on V, bisection on η_P so the realised KL is ε), then fit the actor by weighted
maximum likelihood, max Σ w_i log π(a_i|s_i), onto the dual's weights
w_i ∝ exp(δ_i/η_P). The update takes the actor and the dual: no surrogate is involved.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tensordict.nn import TensorDictModule
    >>> from torchrl.modules import ProbabilisticActor
    >>> from torchrl_mirror.objectives import REPSDualLoss
    >>> actor = ProbabilisticActor(
    ...     TensorDictModule(torch.nn.Linear(3, 2), ["observation"], ["logits"]),
    ...     in_keys=["logits"], distribution_class=torch.distributions.Categorical)
    >>> batch = TensorDict({"observation": torch.randn(64, 3),
    ...                     "action": torch.randint(0, 2, (64,)),
    ...                     "advantage": torch.randn(64)}, [64])
    >>> reps = ClosedForm(actor, REPSDualLoss(None, epsilon=0.1, form="advantage"),
    ...                   fit_steps=20)
    >>> round(float(reps.step(batch)["kl"]), 6)
    0.1
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torch.nn.utils import parameters_to_vector, vector_to_parameters

from torchrl_mirror.objectives import REPSDualLoss
from torchrl_mirror.objectives.common import (
    PolicyLossModule,
    check_non_negative,
    check_positive,
    check_positive_int,
)
from torchrl_mirror.optim.update import PolicyUpdate

__all__ = ["ClosedForm", "ClosedFormSettings"]


@dataclass
class ClosedFormSettings:
    """The REPS step's settings.

    Args:
        dual_iterations: L-BFGS iterations on V in each round.
        fit_lr: learning rate of the Adam fit of the policy.
        fit_steps: gradient steps of the weighted maximum-likelihood fit.
        dual_rounds: rounds of (η_P by bisection, V by L-BFGS) when η_P is learned.
        min_ess: warn (``RuntimeWarning``) when the weights' effective sample size falls
            below this fraction of the batch (one sample dominating the fit).
    """

    dual_iterations: int = 100
    fit_lr: float = 1e-2
    fit_steps: int = 200
    dual_rounds: int = 4
    min_ess: float = 0.01

    def __post_init__(self) -> None:
        self.dual_iterations = check_positive_int("dual_iterations", self.dual_iterations)
        self.fit_lr = check_positive("fit_lr", self.fit_lr)
        self.fit_steps = check_positive_int("fit_steps", self.fit_steps)
        self.dual_rounds = check_positive_int("dual_rounds", self.dual_rounds)
        self.min_ess = check_non_negative("min_ess", self.min_ess)
        if not self.min_ess <= 1:
            raise ValueError(f"min_ess must be in [0, 1], got {self.min_ess}")


class ClosedForm(PolicyUpdate):
    """REPS's step on ``actor`` from ``dual``.

    Args:
        actor: a TorchRL ``ProbabilisticActor``, the policy fitted onto the weights.
        dual: :class:`~torchrl_mirror.objectives.REPSDualLoss` (V's network, η_P, ε).
        action_key: where the batch holds the action taken.
        optimizer: a torch optimizer over the actor's parameters for the fit (Adam with
            ``fit_lr`` by default).
        **settings: the fields of :class:`ClosedFormSettings`.

    Diagnostics: ``dual``, ``temperature``, ``kl`` (realised D_S of the reweighted batch),
    ``ess``, ``weighted_nll``, ``restored`` (an L-BFGS result was non-finite and undone),
    ``iteration``.
    """

    mode = "closed_form"

    def __init__(self, actor: TensorDictModule, dual: REPSDualLoss, *,
                 action_key: NestedKey = "action",
                 optimizer: torch.optim.Optimizer | None = None, **settings) -> None:
        if not isinstance(dual, REPSDualLoss):
            raise ValueError(f"mode='closed_form' needs a REPSDualLoss (dual=), got {dual!r}")
        config = ClosedFormSettings(**settings)
        params = [p for p in actor.parameters() if p.requires_grad]
        super().__init__(config, params,
                         optimizer or torch.optim.Adam(params, lr=config.fit_lr))
        self.actor, self.dual, self.action_key = actor, dual, action_key

    def _log_prob(self, batch: TensorDictBase, action: torch.Tensor) -> torch.Tensor:
        inputs = batch.select(*self.actor.in_keys, strict=False).copy()
        log_prob = self.actor.get_dist(inputs).log_prob(action)
        return PolicyLossModule.per_state(log_prob, batch)

    def _step(self, batch: TensorDictBase) -> TensorDict:
        flat = batch.reshape(-1).clone(False)  # the caches below stay off the caller's batch
        if self.dual.next_value == "state_action_mean":  # the groups do not depend on V
            flat.set(self.dual.tensor_keys.state_action_group,
                     self.dual.state_action_groups(flat))
        self.dual.cache_value_features(flat)  # φ(s), φ(s') once, not at every L-BFGS call
        solved = _solve_reps_dual(self.dual, flat, self.config)
        extras = solved["extras"]
        ess = extras.ess.item()
        if ess < self.config.min_ess:
            warnings.warn(
                f"REPS: effective sample size {ess * flat.numel():.1f} of {flat.numel()} "
                f"samples ({ess:.2%} < min_ess={self.config.min_ess:.2%}): a few samples "
                "dominate the weights; lower epsilon or collect more frames per batch",
                RuntimeWarning, stacklevel=3,
            )
        weights = extras.weights
        action = flat.get(self.action_key)
        theta_old = parameters_to_vector(self._params).detach().clone()
        nll = torch.tensor(float("nan"))
        for _ in range(self.config.fit_steps):
            log_prob = self._log_prob(flat, action)
            nll = -(weights.to(log_prob.dtype) * log_prob).sum()
            if not torch.isfinite(nll):  # never hand a NaN policy to the collector
                vector_to_parameters(theta_old, self._params)
                raise FloatingPointError(
                    "MirrorDescent(closed_form): the weighted maximum-likelihood fit became "
                    "non-finite; the policy was restored; lower fit_lr"
                )
            self.optimizer.zero_grad()
            nll.backward()
            self.optimizer.step()
        return TensorDict(
            {
                "dual": solved["value"].detach(),
                "temperature": self.dual.temperature.detach(),
                "kl": extras.kl,
                "ess": extras.ess,
                "weighted_nll": nll.detach(),
                "restored": torch.tensor(solved["restored"]),
            },
            batch_size=[],
        )


def _solve_reps_dual(dual: REPSDualLoss, batch, config: ClosedFormSettings) -> dict:
    """Minimise the jointly convex ĝ over (V, η_P): ``dual_rounds`` rounds of block
    coordinates — η_P by bisection on its optimality condition ∂ĝ/∂η_P = ε − KL(w) = 0
    (V fixed), then V by L-BFGS (η_P fixed) — as a safe start for a joint L-BFGS, and a
    last bisection on η_P. The realised KL is therefore ε whenever the batch can reach
    it, and never NaN: a non-finite L-BFGS result is undone."""
    learn_temperature = isinstance(dual.log_temperature, torch.nn.Parameter)
    epsilon = float(dual.epsilon)
    value_params = ([] if dual.value_network is None else
                    [p for p in dual.value_network.parameters() if p.requires_grad])
    restored = False
    # rounds of (η_P | V) then (V | η_P): a safe start for the joint solve
    for _ in range(config.dual_rounds if learn_temperature else 1):
        if learn_temperature:
            _bisect_temperature(dual, batch, epsilon)
        if not value_params or not _lbfgs(dual, batch, value_params, config.dual_iterations):
            restored = bool(value_params)
            break
    if learn_temperature and value_params and not restored:  # then (V, η_P) jointly
        restored = not _lbfgs(dual, batch, [*value_params, dual.log_temperature],
                              config.dual_iterations)
    if learn_temperature:
        _bisect_temperature(dual, batch, epsilon)
    with torch.no_grad():
        value, extras = dual.dual(batch)
    return {"value": value, "extras": extras, "restored": restored}


def _lbfgs(dual: REPSDualLoss, batch, params: list, iterations: int) -> bool:
    """L-BFGS on ĝ over ``params``; a non-finite result is undone (returns False)."""
    saved = [p.detach().clone() for p in params]
    lbfgs = torch.optim.LBFGS(params, lr=1.0, max_iter=iterations, line_search_fn="strong_wolfe",
                              tolerance_grad=1e-10, tolerance_change=1e-12)

    def closure():
        lbfgs.zero_grad()
        value = dual(batch)["loss_reps_dual"]
        value.backward()
        return value

    try:
        lbfgs.step(closure)
        with torch.no_grad():
            finite = math.isfinite(dual.dual(batch)[0].item())
    except ValueError:  # non-finite Bellman errors along the line search
        finite = False
    if not finite:
        with torch.no_grad():
            for p, s in zip(params, saved, strict=True):
                p.copy_(s)
    return finite


@torch.no_grad()
def _bisect_temperature(dual: REPSDualLoss, batch, epsilon: float) -> None:
    """The η_P with realised KL(w_η‖uniform) = ε (V fixed), to a relative 1e-9; KL falls
    monotonically in η_P. If no η_P reaches ε (ties, or ε ≥ the largest KL the batch
    allows) the smallest η_P of the search, 1e-12 of the spread of δ̂, is kept."""
    delta = dual.bellman_error(batch).double()
    n = delta.numel()
    spread = float(delta.max() - delta.min())
    if not spread > 0:  # every weight is 1/N whatever η_P
        return

    def kl_at(log_t: float) -> float:
        w = torch.softmax(delta / math.exp(log_t), 0)
        return float((w * torch.log(w * n).where(w > 0, torch.zeros_like(w))).sum())

    lo, hi = math.log(spread) - 28.0, math.log(spread) + 12.0  # KL(hi) ≈ 0
    if kl_at(lo) <= epsilon:
        dual.set_temperature(math.exp(lo))
        return
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        if kl_at(mid) <= epsilon:
            hi = mid
        else:
            lo = mid
    dual.set_temperature(math.exp(hi))  # the side where KL ≤ ε
