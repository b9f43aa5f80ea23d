r"""TorchRL's Ray collector as the recipes use it: remote workers seeded apart, on the
run's device, with Ray started quietly.

``Collector(make_env, policy, backend="ray", num_collectors=N)`` builds every worker's
envs from the same ``make_env``: with a seed inside it, the N workers would step the
same episodes. :func:`make_ray_collector` re-seeds them through the collector's own
``set_seed``, which chains the seed from worker to worker, so no two start alike.

    collector = make_ray_collector(partial(make_env, "CartPole-v1", 4), actor,
                                   num_collectors=2, frames_per_batch=1024,
                                   total_frames=100_000, seed=0, sync=True)
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import torch
from tensordict.nn import TensorDictModule
from torchrl.envs import EnvBase

__all__ = ["make_ray_collector"]


def make_ray_collector(
    make_env: Callable[..., EnvBase],
    policy: TensorDictModule,
    *,
    num_collectors: int,
    frames_per_batch: int,
    total_frames: int,
    seed: int,
    sync: bool,
    device: torch.device | str = "cpu",
):
    """A TorchRL Ray collector over ``num_collectors`` workers, each building its envs
    with ``make_env(device=device)`` and seeded apart from ``seed``.

    ``sync=True`` gathers one batch from every worker with the current weights (what an
    on-policy step needs); ``sync=False`` yields each worker's batch as it comes (A3C).
    """
    import ray
    from torchrl.collectors import Collector

    if not ray.is_initialized():
        ray.init(log_to_driver=False, include_dashboard=False)

    collector = Collector(
        partial(make_env, device=device), policy, backend="ray",
        num_collectors=num_collectors, sync=sync, frames_per_batch=frames_per_batch,
        total_frames=total_frames,
    )
    collector.set_seed(seed)  # worker k gets the seed worker k - 1 hands on
    return collector
