r"""Step-size schedules η_1, η_2, … for iterating exact mirror descent and dual averaging.

Exact mirror descent with steps η_1..η_K equals one regularized problem with the
cumulative step Σ_{j≤K} η_j (docs/theory.md), so the gap after K steps is at
most D(μ*‖μ_1) / Σ_{j≤K} η_j: constant steps give O(1/K), linearly growing steps
O(1/K²), geometric steps a linear (exponential) rate. Dual averaging uses η_k itself as
the weight of the k-th problem and converges only if η_k → ∞.

Example:
    >>> s = StepSizeSchedule("geometric", step_size=1.0, ratio=2.0)
    >>> [s(k) for k in (1, 2, 3)]
    [1.0, 2.0, 4.0]
    >>> s.cumulative(3)
    7.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["StepSizeSchedule", "CumulativeSchedule", "SCHEDULE_KINDS"]

SCHEDULE_KINDS = ("constant", "linear", "geometric")
"""The step-size schedules η_k: ``"constant"``, ``"linear"`` (η_k = η_1 k) and
``"geometric"`` (η_k = η_1 · ratio^(k−1))."""


@dataclass(frozen=True)
class StepSizeSchedule:
    """η_k for k = 1, 2, …: ``constant`` η_k = c, ``linear`` η_k = c·k, ``geometric``
    η_k = c·ratio^(k−1).

    Args:
        kind: one of ``constant``, ``linear``, ``geometric``.
        step_size: c > 0, the first step.
        ratio: growth factor of the geometric schedule (> 1).
    """

    kind: str = "constant"
    step_size: float = 1.0
    ratio: float = 2.0

    def __post_init__(self) -> None:
        if self.kind not in SCHEDULE_KINDS:
            raise ValueError(f"schedule kind must be one of {SCHEDULE_KINDS}, got {self.kind!r}")
        if not (self.step_size > 0 and math.isfinite(self.step_size)):
            raise ValueError(f"step_size must be a positive finite number, got {self.step_size}")
        if self.kind == "geometric" and not (self.ratio > 1 and math.isfinite(self.ratio)):
            raise ValueError(f"ratio must be a finite number > 1, got {self.ratio}")

    def __call__(self, k: int) -> float:
        if k < 1:
            raise ValueError(f"step index k starts at 1, got {k}")
        if self.kind == "constant":
            return float(self.step_size)
        if self.kind == "linear":
            return float(self.step_size * k)
        return float(self.step_size * self.ratio ** (k - 1))

    def cumulative(self, k: int) -> float:
        """Σ_{j≤k} η_j."""
        return float(sum(self(j) for j in range(1, k + 1)))


@dataclass(frozen=True)
class CumulativeSchedule:
    """η_k = Σ_{j≤k} base(j): the dual-averaging weights that reproduce mirror descent
    with steps ``base`` exactly (MD with η_1..η_k equals one problem with Σ η_j).

    Example:
        >>> CumulativeSchedule(StepSizeSchedule("constant", 2.0))(3)
        6.0
    """

    base: StepSizeSchedule

    def __call__(self, k: int) -> float:
        if k < 1:
            raise ValueError(f"step index k starts at 1, got {k}")
        return self.base.cumulative(k)

    def cumulative(self, k: int) -> float:
        return float(sum(self(j) for j in range(1, k + 1)))
