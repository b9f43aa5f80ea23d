r"""Iterate the five exact methods of the unified view and record their optimality gap.

| name | update | report |
|---|---|---|
| ``reps`` | mirror descent with D_S | eq. 32 |
| ``trpo_exact`` | mirror descent with D_C | eq. 35 |
| ``trpo_linearized`` | π ∝ π_k exp(η A^{π_k}) | eq. 36 |
| ``da_conditional`` | dual averaging with R_C (A3C, Neu et al.'s fix) | eqs. 37–38 |
| ``da_shannon`` | dual averaging with R_S | eq. 27 |

Mirror-descent methods take η_k as the k-th step; dual-averaging methods take η_k as the
weight of the k-th regularized problem. Because MD with steps η_1..η_K equals one problem
with Σ η_j, mirror descent with a constant schedule traces the same policies as dual
averaging with the linear schedule of the same constant.

Example:
    >>> from torchrl_mirror.exact import FiniteMDP, StepSizeSchedule
    >>> mdp = FiniteMDP.river_swim(6)
    >>> t = optimality_trace(mdp, "trpo_exact", StepSizeSchedule("geometric", 4.0), 15)
    >>> t.gaps[-1] < 1e-10 and t.iterations_to(1e-6) <= 15
    True
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from torchrl_mirror.exact.mdp import FiniteMDP
from torchrl_mirror.exact.schedules import StepSizeSchedule
from torchrl_mirror.exact.steps import dual_averaging_step, mirror_descent_step

__all__ = ["METHODS", "OptimalityTrace", "optimality_trace"]

_Update = Callable[[FiniteMDP, torch.Tensor, float], torch.Tensor]

METHODS: dict[str, _Update] = {
    "reps": lambda mdp, pi, eta: mirror_descent_step(mdp, pi, eta, "shannon"),
    "trpo_exact": lambda mdp, pi, eta: mirror_descent_step(mdp, pi, eta, "conditional"),
    "trpo_linearized": lambda mdp, pi, eta: mirror_descent_step(
        mdp, pi, eta, "conditional", linearized=True
    ),
    "da_conditional": lambda mdp, pi, eta: dual_averaging_step(mdp, eta, "conditional"),
    "da_shannon": lambda mdp, pi, eta: dual_averaging_step(mdp, eta, "shannon"),
}
"""The exact methods by name: each maps (mdp, π_k, η) to π_{k+1}."""


@dataclass(frozen=True)
class OptimalityTrace:
    """ρ* − ρ(π_k) for k = 0..K of one method (k = 0 is the uniform policy).

    Attributes:
        method: a key of :data:`METHODS`.
        rho_star: the LP optimum ρ*.
        rhos: ρ(π_k), k = 0..K.
        gaps: ρ* − ρ(π_k), k = 0..K.
        step_sizes: η_k, k = 1..K.
    """

    method: str
    rho_star: float
    rhos: list[float]
    gaps: list[float]
    step_sizes: list[float]

    def iterations_to(self, target: float) -> int | None:
        """The first k with gap ≤ target, or None if the trace never gets there."""
        return next((k for k, gap in enumerate(self.gaps) if gap <= target), None)


def optimality_trace(
    mdp: FiniteMDP,
    method: str,
    schedule: StepSizeSchedule,
    n_iterations: int,
    rho_star: float | None = None,
) -> OptimalityTrace:
    """Run ``method`` for ``n_iterations`` steps from the uniform policy.

    Args:
        mdp: the known MDP.
        method: one of :data:`METHODS`.
        schedule: η_k.
        n_iterations: K ≥ 1.
        rho_star: ρ*, solved with :meth:`FiniteMDP.solve` when not given.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {method!r}")
    if n_iterations < 1:
        raise ValueError(f"n_iterations must be ≥ 1, got {n_iterations}")
    update = METHODS[method]
    rho_star = float(mdp.solve().rho) if rho_star is None else float(rho_star)
    pi = mdp.uniform_policy()
    rhos = [float(mdp.evaluate(pi).rho)]
    steps = []
    for k in range(1, n_iterations + 1):
        steps.append(schedule(k))
        pi = update(mdp, pi, steps[-1])
        rhos.append(float(mdp.evaluate(pi).rho))
    return OptimalityTrace(
        method=method,
        rho_star=rho_star,
        rhos=rhos,
        gaps=[rho_star - rho for rho in rhos],
        step_sizes=steps,
    )
