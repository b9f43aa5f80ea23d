r"""Torch's CPU threads for one phase of a training loop.

An on-policy iteration has two phases that want different thread counts. While the
batch is collected the policy acts on a handful of observations per step, and the cores
belong to the emulators (``env.emulator_threads``) and the Python step around them; one
torch thread is right there. The update that follows (GAE, the trust-region step's
Fisher-vector products, the critic's epochs) is a few large matrix products over the
whole batch, while the emulators wait for the next batch: every core can serve it.
:func:`torch_threads` switches the count for a ``with`` block and puts the previous one
back; :func:`update_threads` reads the setting a recipe takes for the update phase.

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

__all__ = ["available_cores", "torch_threads", "update_threads"]


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def update_threads(setting: int | None, *, threads: int) -> int:
    """The torch threads of the update phase: ``None`` → ``threads`` (the collection's
    count, the same as before this setting existed); ``0`` → one per available core;
    ``n ≥ 1`` → ``n``. Anything else raises a one-line ``ValueError`` naming
    ``update_threads``."""
    if setting is None:
        return threads
    if not isinstance(setting, int) or isinstance(setting, bool) or setting < 0:
        raise ValueError(f"update_threads: must be null (as threads), 0 (one per core) or an "
                         f"integer ≥ 1, got {setting!r}")
    return setting or available_cores()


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
