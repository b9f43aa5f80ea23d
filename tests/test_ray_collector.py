"""make_ray_collector: TorchRL's Ray collector with every worker's envs seeded apart."""

from __future__ import annotations

from functools import partial

import pytest
import torch
from torchrl.data import OneHot

from torchrl_mirror.envs import make_env
from torchrl_mirror.models import make_actor
from torchrl_mirror.training import make_ray_collector

pytestmark = pytest.mark.slow  # starts Ray


def test_the_workers_first_observations_differ():
    torch.manual_seed(0)
    actor = make_actor(4, OneHot(2))
    collector = make_ray_collector(partial(make_env, "CartPole-v1", 4), actor,
                                   num_collectors=2, frames_per_batch=64, total_frames=64,
                                   seed=0, sync=True)
    try:
        batch = next(iter(collector))
    finally:
        collector.shutdown()
    assert batch.numel() == 64
    first = batch["observation"].reshape(2, 4, -1, 4)[:, :, 0]  # [worker, env, obs]
    assert not torch.equal(first[0], first[1])  # the two workers start different episodes
    assert all(len({tuple(o.tolist()) for o in w}) == 4 for w in first)  # and so do envs
