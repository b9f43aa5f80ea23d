r"""Torch's CPU threads for one phase of a training loop.

An on-policy iteration has two phases that want different thread counts. While the
batch is collected the policy acts on a handful of observations per step, and the cores
belong to the emulators (``env.emulator_threads``) and the Python step around them; one
torch thread is right there. The update that follows (GAE, the trust-region step's
Fisher-vector products, the critic's epochs) is a few large matrix products over the
whole batch, while the emulators wait for the next batch: every core can serve it.
:func:`torch_threads` switches the count for a ``with`` block and puts the previous one
back; :func:`update_threads` reads the setting a recipe takes for the update phase, whose
``"auto"`` gives every core to a lone run and keeps the collection's count for the jobs
of a ``--multirun`` (:func:`hydra_multirun`), which share the cores.

Example:
    >>> import torch
    >>> torch.set_num_threads(1)
    >>> with torch_threads(2):
    ...     torch.get_num_threads()
    2
    >>> torch.get_num_threads()
    1
    >>> update_threads(None, threads=1), update_threads(3, threads=1)
    (1, 3)
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

import torch

__all__ = ["available_cores", "hydra_multirun", "torch_threads", "update_threads"]


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def update_threads(setting: int | str | None, *, threads: int,
                   side_by_side: bool = False) -> int:
    """The torch threads of the update phase: ``None`` → ``threads`` (the collection's
    count, the same as before this setting existed); ``0`` → one per available core;
    ``n ≥ 1`` → ``n``; ``"auto"`` → one per core for a run alone on the machine and
    ``threads`` when ``side_by_side`` (jobs of a ``--multirun`` share the cores, and
    every core for each oversubscribes them: :func:`hydra_multirun` tells a recipe).
    Anything else raises a one-line ``ValueError`` naming ``update_threads``. The count
    changes the update's floating-point sums, so a run repeats bit for bit only on the
    same count (recipes record it in summary.json's ``threads``).

    Example:
        >>> update_threads("auto", threads=1, side_by_side=True)
        1
    """
    if setting is None:
        return threads
    if setting == "auto":
        return threads if side_by_side else available_cores()
    if not isinstance(setting, int) or isinstance(setting, bool) or setting < 0:
        raise ValueError(f"update_threads: must be null (as threads), 0 (one per core), auto "
                         f"(0 alone, null in a --multirun) or an integer ≥ 1, got {setting!r}")
    return setting or available_cores()


def hydra_multirun() -> bool:
    """Whether this process runs a job of a Hydra ``--multirun`` (whose launcher may run
    its jobs side by side), from Hydra's own record of the run; ``False`` outside Hydra."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with ``torch.set_num_threads(n)``; the count before it is restored on
    exit, also when the block raises. The count is the process's (torch's intra-op pool),
    not the calling Python thread's."""
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ValueError(f"torch_threads: n must be an integer ≥ 1, got {n!r}")
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)
