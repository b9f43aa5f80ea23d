r"""Learning rates that follow the run's progress, not the optimizer's own step count.

A3C (Mnih et al. 2016, §8) anneals the learning rate linearly to zero over the run,

    lr(T) = lr₀ · max(0, 1 − T / T_max),

where T counts the frames of **all** workers. Each Hogwild worker has its own optimizer
object (over shared statistics) and steps at its own pace, so a scheduler driven by the
worker's step count would decay each worker on its own clock. :func:`progress_lr_decay`
wraps :class:`torch.optim.lr_scheduler.LambdaLR` with a factor read from ``progress()``,
a callable returning T / T_max (e.g. from shared-memory frame counters), so every worker
applies the same rate at the same global frame, and a resumed run continues the decay
from where it stopped.

Example:
    >>> import torch
    >>> w = torch.nn.Parameter(torch.zeros(1))
    >>> opt = torch.optim.SGD([w], lr=0.1)
    >>> frames = {"done": 0}
    >>> decay = progress_lr_decay(opt, lambda: frames["done"] / 1000, "linear")
    >>> frames["done"] = 250
    >>> decay.step()
    >>> round(opt.param_groups[0]["lr"], 6)
    0.075
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch.optim.lr_scheduler import LambdaLR

__all__ = ["LR_SCHEDULES", "progress_lr_decay"]

LR_SCHEDULES = ("constant", "linear")
"""``"linear"``: lr₀ · max(0, 1 − progress), A3C's annealing to 0; ``"constant"``: lr₀."""


def _factor(schedule: str, progress: float) -> float:
    if schedule == "constant":
        return 1.0
    return max(0.0, 1.0 - progress)


def progress_lr_decay(optimizer: torch.optim.Optimizer, progress: Callable[[], float],
                      schedule: str = "linear") -> LambdaLR:
    """A ``LambdaLR`` whose factor is ``max(0, 1 − progress())`` (``"linear"``) or 1
    (``"constant"``); call ``.step()`` after each optimizer step. The rate is set from
    the current progress at construction too."""
    if schedule not in LR_SCHEDULES:
        raise ValueError(f"optim.lr_schedule must be one of {list(LR_SCHEDULES)}, "
                         f"got {schedule!r}")
    return LambdaLR(optimizer, lambda _step: _factor(schedule, float(progress())))
