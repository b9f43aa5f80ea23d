r"""Torch's CPU threads for one phase of a training loop.

An on-policy iteration has two phases that want different thread counts. While the
batch is collected the policy acts on a handful of observations per step, and the cores
belong to the emulators (``env.emulator_threads``) and the Python step around them; one
torch thread is right there. The update that follows (GAE, the trust-region step's
Fisher-vector products, the critic's epochs) is a few large matrix products over the
whole batch, while the emulators wait for the next batch: every core can serve it.
:func:`torch_threads` switches the count for a ``with`` block and puts the previous one
back; :func:`update_threads` reads the setting a recipe takes for the update phase, whose
``"auto"`` gives every core to a run and keeps the collection's count for the jobs of a
parallel ``--multirun`` (:func:`hydra_jobs_side_by_side`), which share the cores.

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

__all__ = ["available_cores", "hydra_jobs_side_by_side", "resumed_update_threads",
           "torch_threads", "update_threads"]


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def update_threads(setting: int | str | None, *, threads: int,
                   side_by_side: bool = False) -> int:
    """The torch threads of the update phase: ``None`` → ``threads`` (the collection's
    count, the same as before this setting existed); ``0`` → one per available core;
    ``n ≥ 1`` → ``n``; ``"auto"`` → one per core, or ``threads`` when ``side_by_side``
    (jobs that run at once share the cores, and every core for each oversubscribes
    them). A recipe passes :func:`hydra_jobs_side_by_side`, which knows only of the jobs
    of its own Hydra ``--multirun``: separate processes started side by side take
    ``null``. Anything else raises a one-line ``ValueError`` naming ``update_threads``.
    The count changes the update's floating-point sums, so a run repeats bit for bit
    only on the same count (recipes record it in summary.json's ``threads`` and in their
    checkpoints, :func:`resumed_update_threads`).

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
                         f"(0, or null for the jobs of a parallel --multirun) or an integer "
                         f"≥ 1, got {setting!r}")
    return setting or available_cores()


def hydra_jobs_side_by_side(hydra_cfg=None) -> bool:
    """Whether this process runs a job of a Hydra ``--multirun`` whose launcher runs jobs
    at once: not outside Hydra or in a single run, not on the basic launcher (one job
    after another) or joblib with ``n_jobs=1``; yes on joblib otherwise and on Ray.
    ``hydra_cfg`` (the ``hydra`` node: ``mode`` and ``launcher``) defaults to Hydra's
    process-wide record of the current app, so call it from inside the job.

    Example:
        >>> hydra_jobs_side_by_side({"mode": "MULTIRUN", "launcher": {
        ...     "_target_": "hydra._internal.core_plugins.basic_launcher.BasicLauncher"}})
        False
    """
    if hydra_cfg is None:
        from hydra.core.hydra_config import HydraConfig

        if not HydraConfig.initialized():
            return False
        hydra_cfg = HydraConfig.get()
    mode = hydra_cfg.get("mode")
    if getattr(mode, "name", mode) != "MULTIRUN":  # hydra.types.RunMode, or its name
        return False
    launcher = hydra_cfg.get("launcher") or {}
    target = str(launcher.get("_target_", ""))
    if target.endswith("BasicLauncher"):
        return False
    return not (target.endswith("JoblibLauncher") and launcher.get("n_jobs") == 1)


def resumed_update_threads(setting: int | str | None, resolved: int,
                           saved: int | None) -> int:
    """The update's thread count for a run resumed from a checkpoint whose run used
    ``saved`` (``None``: not recorded): with ``update_threads=auto`` the saved count, so
    the resumed run goes on as the uninterrupted one would; otherwise ``resolved``, this
    run's count. Prints one ``resume:`` line when the count differs from the saved one or
    is taken from it.

    Example:
        >>> resumed_update_threads("auto", 2, 1)
        resume: update_threads=auto keeps the checkpoint's run's 1 update thread(s)
        1
    """
    if saved is None or saved == resolved:
        return resolved
    if setting == "auto":
        print(f"resume: update_threads=auto keeps the checkpoint's run's {saved} update "
              "thread(s)")
        return saved
    print(f"resume: the update runs on {resolved} thread(s), the checkpoint's run on {saved}: "
          "the resumed run is not the uninterrupted one bit for bit")
    return resolved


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
