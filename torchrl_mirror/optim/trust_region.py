r"""TRPO's trust-region step (Schulman et al. 2015; the report's eq. 42): mirror descent
with D_C as a hard bound.

maximise L(θ) = Ê[π_θ/q · Â] subject to Ê_x KL ≤ δ. Natural gradient s = F⁻¹g by
conjugate gradient on Fisher-vector products (Hessian-vector products of the mean KL),
step β = √(2δ / sᵀFs), then a backtracking line search that accepts a step only if the
surrogate improved, the KL (in the divergence loss's direction) is within δ and both are
finite; otherwise every parameter is restored exactly.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tensordict.nn import TensorDictModule
    >>> from torchrl.envs.utils import ExplorationType, set_exploration_type
    >>> from torchrl.modules import ProbabilisticActor
    >>> from torchrl_mirror.objectives import ConditionalDivergenceLoss, SurrogateLoss
    >>> torch.manual_seed(0)  # doctest: +ELLIPSIS
    <...>
    >>> actor = ProbabilisticActor(
    ...     TensorDictModule(torch.nn.Linear(4, 3), ["observation"], ["logits"]),
    ...     in_keys=["logits"], distribution_class=torch.distributions.Categorical,
    ...     return_log_prob=True)
    >>> with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
    ...     batch = actor(TensorDict({"observation": torch.randn(256, 4)}, [256]))
    >>> batch["advantage"] = torch.randn(256, 1)
    >>> trpo = TrustRegion(SurrogateLoss(actor), ConditionalDivergenceLoss(actor), max_kl=0.01)
    >>> info = trpo.step(batch)
    >>> bool(info["accepted"]) and float(info["kl"]) <= 0.01
    True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from torch.nn.utils import parameters_to_vector, vector_to_parameters

from torchrl_mirror.objectives import ConditionalDivergenceLoss, SurrogateLoss
from torchrl_mirror.objectives.common import (
    check_non_negative,
    check_positive,
    check_positive_int,
)
from torchrl_mirror.optim.cg import conjugate_gradient
from torchrl_mirror.optim.fisher import flat_grad, kl_hessian_vector_product
from torchrl_mirror.optim.update import PolicyUpdate, check_policy_losses

__all__ = ["TrustRegion", "TrustRegionSettings", "STATUS"]

STATUS = ("accepted", "line_search_failed", "non_finite_direction")


@dataclass
class TrustRegionSettings:
    """The trust-region step's settings.

    Args:
        max_kl: δ > 0, the bound on the mean KL.
        cg_iterations: conjugate-gradient iterations (Fisher-vector products).
        cg_damping: λ added to F (F + λI), ≥ 0.
        cg_residual_tol: CG stops when ‖r‖² is below this.
        backtrack_ratio: the line search shrinks the step by this factor, in (0, 1).
        max_backtracks: line-search trials.
        accept_ratio: also require actual ≥ accept_ratio · expected improvement (≥ 0).
        fisher_stride: the Fisher-vector products average the KL's Hessian over every
            ``fisher_stride``-th row of the batch (1: all rows). Schulman et al. (2015,
            §8) estimate the Fisher on 10% of the data (``fisher_stride=10``): each
            product then costs a tenth, while the gradient, the step's scale and the
            line search still use the whole batch.
    """

    max_kl: float = 0.01
    cg_iterations: int = 10
    cg_damping: float = 0.1
    cg_residual_tol: float = 1e-10
    backtrack_ratio: float = 0.8
    max_backtracks: int = 10
    accept_ratio: float = 0.0
    fisher_stride: int = 1

    def __post_init__(self) -> None:
        self.fisher_stride = check_positive_int("fisher_stride", self.fisher_stride)
        self.max_kl = check_positive("max_kl", self.max_kl)
        self.cg_iterations = check_positive_int("cg_iterations", self.cg_iterations)
        self.max_backtracks = check_positive_int("max_backtracks", self.max_backtracks)
        self.cg_damping = check_non_negative("cg_damping", self.cg_damping)
        self.cg_residual_tol = check_non_negative("cg_residual_tol", self.cg_residual_tol)
        self.accept_ratio = check_non_negative("accept_ratio", self.accept_ratio)
        ratio = check_positive("backtrack_ratio", self.backtrack_ratio)
        if not ratio < 1:
            raise ValueError(f"backtrack_ratio must be in (0, 1), got {self.backtrack_ratio}")
        self.backtrack_ratio = ratio


class TrustRegion(PolicyUpdate):
    """TRPO's step on the actor of ``surrogate`` and ``divergence`` (the same actor).

    Args:
        surrogate: :class:`~torchrl_mirror.objectives.SurrogateLoss`, the objective.
        divergence: :class:`~torchrl_mirror.objectives.ConditionalDivergenceLoss`, the KL
            that is bounded (in its ``direction``) and whose Hessian is the metric.
        **settings: the fields of :class:`TrustRegionSettings`; an unknown name raises
            ``TypeError``.

    Diagnostics: ``accepted``, ``kl``, ``surrogate_before``, ``surrogate_after``,
    ``expected_improvement``, ``actual_improvement``, ``backtracks``, ``cg_residual``,
    ``cg_iterations``, ``step_scale``, ``status`` (an index into
    ``torchrl_mirror.optim.trust_region.STATUS``), ``iteration``.
    """

    mode = "trust_region"

    def __init__(self, surrogate: SurrogateLoss, divergence: ConditionalDivergenceLoss,
                 **settings) -> None:
        params = check_policy_losses("TrustRegion", surrogate, divergence)
        super().__init__(TrustRegionSettings(**settings), params)
        self.surrogate, self.divergence = surrogate, divergence

    def _step(self, batch: TensorDictBase) -> TensorDict:
        config, surrogate, divergence, params = (self.config, self.surrogate, self.divergence,
                                                 self._params)
        theta_old = parameters_to_vector(params).detach().clone()

        def evaluate() -> tuple[float, float]:
            with torch.no_grad():
                surr = surrogate.per_example(batch)[0].mean().item()
                kl = divergence.divergence(batch).mean().item()
            return surr, kl

        # 1. g = ∇ surrogate and the Fisher-vector product at θ_old
        batch = surrogate.with_advantage(batch)  # GAE once, not once per line-search trial
        surr_value = surrogate.per_example(batch)[0].mean()
        surr_old = surr_value.item()
        g = flat_grad(surr_value, params)
        rows = batch if config.fisher_stride == 1 else (
            batch.reshape(-1)[::config.fisher_stride])
        Fv = kl_hessian_vector_product(divergence.divergence(rows).mean(), params,
                                       config.cg_damping)
        # 2. s = F⁻¹ g, β = √(2δ / sᵀFs)
        s, cg = conjugate_gradient(Fv, g, config.cg_iterations, config.cg_residual_tol)
        sFs = (s @ Fv(s)).item()
        expected_full = float("nan")
        status, backtracks, kl_new, surr_new = "non_finite_direction", 0, 0.0, surr_old
        accepted = False
        beta = math.sqrt(2 * config.max_kl / sFs) if sFs > 0 and math.isfinite(sFs) else 0.0
        if beta > 0 and torch.isfinite(s).all() and math.isfinite(surr_old):
            full_step = beta * s
            expected_full = (g @ full_step).item()
            status = "line_search_failed"
            # 3. backtracking line search
            for backtracks in range(config.max_backtracks):  # noqa: B007
                fraction = config.backtrack_ratio**backtracks
                vector_to_parameters(theta_old + fraction * full_step, params)
                surr_new, kl_new = evaluate()
                improvement = surr_new - surr_old
                if (
                    math.isfinite(surr_new)
                    and math.isfinite(kl_new)
                    and kl_new <= config.max_kl
                    and improvement > 0
                    and improvement >= config.accept_ratio * fraction * expected_full
                ):
                    accepted, status = True, "accepted"
                    break
        if not accepted:
            vector_to_parameters(theta_old, params)  # bit-for-bit restore
            surr_new, kl_new = surr_old, 0.0
        fraction = config.backtrack_ratio**backtracks if accepted else 0.0
        return TensorDict(
            {
                "accepted": torch.tensor(accepted),
                "kl": torch.tensor(kl_new),
                "surrogate_before": torch.tensor(surr_old),
                "surrogate_after": torch.tensor(surr_new),
                "expected_improvement": torch.tensor(fraction * expected_full
                                                     if accepted else float("nan")),
                "actual_improvement": torch.tensor(surr_new - surr_old),
                "backtracks": torch.tensor(backtracks if accepted else config.max_backtracks),
                "cg_residual": torch.tensor(cg.residual),
                "cg_iterations": torch.tensor(cg.iterations),
                "step_scale": torch.tensor(beta * fraction),
                "status": torch.tensor(STATUS.index(status)),
            },
            batch_size=[],
        )
