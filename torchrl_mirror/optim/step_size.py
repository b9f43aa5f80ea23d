r"""MDPO's step-size schedule: the weight 1/t_k of the divergence penalty at iteration k.

Mirror descent with the conditional divergence (report eq. 24 with D_C) solves, at
iteration k of K,

    π_{k+1} = argmax_π  E_{ν_k}[ Σ_a π(a|x) A^{π_k}(x, a) ] − (1/t_k) D_C(π ‖ π_k),

and MDPO (Tomar, Shani, Efroni & Ghavamzadeh 2020) anneals the step size
t_k = t_0 (1 − (k − 1)/K) linearly from t_0 down to t_0/K, so the penalty grows as the
run ends and the last updates are the smallest. ``floor=t_min`` stops the annealing at
t_min, t_k = max(t_0 (1 − (k − 1)/K), t_min), so the penalty never exceeds 1/t_min (0,
the default, is MDPO's schedule). ``kind="constant"`` keeps t_k = t_0.
:meth:`ProximalStepSize.apply` writes 1/t_k into a
:class:`~torchrl_mirror.objectives.ConditionalDivergenceLoss`'s ``coeff`` buffer, which
the :class:`~torchrl_mirror.optim.Proximal` step then minimizes against.

Example:
    >>> schedule = ProximalStepSize(iterations=4, initial=1.0)
    >>> [schedule(k) for k in (1, 2, 3, 4)]
    [1.0, 0.75, 0.5, 0.25]
    >>> schedule.penalty(4)
    4.0
    >>> [ProximalStepSize(iterations=4, floor=0.5)(k) for k in (1, 2, 3, 4)]
    [1.0, 0.75, 0.5, 0.5]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from torchrl_mirror.objectives import ConditionalDivergenceLoss

__all__ = ["ProximalStepSize", "STEP_SIZE_KINDS"]

STEP_SIZE_KINDS = ("linear", "constant")
"""``"linear"``: MDPO's t_k = t_0 (1 − (k − 1)/K); ``"constant"``: t_k = t_0."""


@dataclass(frozen=True)
class ProximalStepSize:
    """t_k for k = 1..K, and the penalty 1/t_k.

    Args:
        iterations: K, the run's number of iterations (≥ 1).
        initial: t_0 > 0, the first step size.
        kind: ``"linear"`` (annealed to t_0/K, MDPO's) or ``"constant"``.
        floor: t_min in [0, t_0], the smallest step a ``"linear"`` schedule anneals to
            (0: none, MDPO's).
    """

    iterations: int
    initial: float = 1.0
    kind: str = "linear"
    floor: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in STEP_SIZE_KINDS:
            raise ValueError(f"step-size kind must be one of {STEP_SIZE_KINDS}, "
                             f"got {self.kind!r}")
        if isinstance(self.iterations, bool) or not isinstance(self.iterations, int) \
                or self.iterations < 1:
            raise ValueError(f"iterations must be an integer ≥ 1, got {self.iterations!r}")
        if not (self.initial > 0 and math.isfinite(self.initial)):
            raise ValueError(f"initial step size must be a positive finite number, "
                             f"got {self.initial}")
        if not (0 <= self.floor <= self.initial):
            raise ValueError(f"step-size floor must be in [0, initial = {self.initial}], "
                             f"got {self.floor}")

    def __call__(self, k: int) -> float:
        """t_k; iterations past K keep t_K."""
        if k < 1:
            raise ValueError(f"iteration k starts at 1, got {k}")
        if self.kind == "constant":
            return float(self.initial)
        k = min(k, self.iterations)
        return float(max(self.initial * (1 - (k - 1) / self.iterations), self.floor))

    def penalty(self, k: int) -> float:
        """1/t_k, the weight of D_C at iteration k."""
        return 1.0 / self(k)

    def apply(self, divergence: ConditionalDivergenceLoss, k: int) -> float:
        """Set ``divergence.coeff`` to 1/t_k (in place, on its device); returns it."""
        value = self.penalty(k)
        with torch.no_grad():
            divergence.coeff.fill_(value)
        return value
