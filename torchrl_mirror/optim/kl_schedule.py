r"""The trust region's bound δ as a function of the run's progress.

TRPO keeps δ fixed (Schulman et al. 2015), so late in a run each accepted step can still
move the policy by up to δ in KL around what it has found. :class:`MaxKLSchedule` anneals δ
linearly from ``initial`` to ``final`` over the run, as A3C anneals its learning rate
(:func:`~torchrl_mirror.optim.progress_lr_decay`) and MDPO its step size
(:class:`~torchrl_mirror.optim.ProximalStepSize`):

    δ(p) = δ₀ + (δ_end − δ₀) · min(1, max(0, p)),   p = frames / total frames.

``kind="constant"`` is δ(p) = δ₀. The schedule is a function of the frames alone, so a
resumed run continues it exactly. Set the step's bound before each step:

Example:
    >>> schedule = MaxKLSchedule(0.02, final=0.005, kind="linear")
    >>> [round(schedule(p), 6) for p in (0.0, 0.5, 1.0, 2.0)]
    [0.02, 0.0125, 0.005, 0.005]
    >>> MaxKLSchedule(0.01)(0.7)
    0.01

With a :class:`~torchrl_mirror.optim.TrustRegion` ``trpo``:
``trpo.config.max_kl = schedule(frames / total_frames)`` before ``trpo.step(batch)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["KL_SCHEDULES", "MaxKLSchedule"]

KL_SCHEDULES = ("constant", "linear")
"""``"constant"``: δ₀ throughout; ``"linear"``: δ₀ to δ_end over the run."""


@dataclass(frozen=True)
class MaxKLSchedule:
    """δ(progress): ``initial`` (δ₀ > 0) annealed to ``final`` (δ_end > 0, needed by
    ``kind="linear"``) as ``progress`` goes from 0 to 1 (clipped to [0, 1])."""

    initial: float
    final: float | None = None
    kind: str = "constant"

    def __post_init__(self) -> None:
        if self.kind not in KL_SCHEDULES:
            raise ValueError(f"max_kl schedule must be one of {list(KL_SCHEDULES)}, "
                             f"got {self.kind!r}")
        if not (math.isfinite(self.initial) and self.initial > 0):
            raise ValueError(f"max_kl must be a finite number > 0, got {self.initial}")
        if self.kind == "linear" and (self.final is None or not math.isfinite(self.final)
                                      or self.final <= 0):
            raise ValueError(f"max_kl_final must be a finite number > 0 with the linear "
                             f"schedule, got {self.final}")

    def __call__(self, progress: float) -> float:
        if self.kind == "constant":
            return self.initial
        p = min(1.0, max(0.0, float(progress)))
        return self.initial + (self.final - self.initial) * p
