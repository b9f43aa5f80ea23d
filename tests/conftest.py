"""Shared fixtures: a deterministic family of random Garnet MDPs of varied size."""

from __future__ import annotations

import pytest
import torch

from torchrl_mirror.exact import FiniteMDP

# One intra-op thread in the test process, as the recipes run (threads: 1). With torch's
# default of one thread per core, a test that shares the 2 cores with a recipe subprocess
# or another job spends its time waiting on its own threads: the dual-averaging
# convergence test took 10 s on 1 thread and 28 s on 2 beside one busy process, and
# 167 s in a loaded slow-tier run.
torch.set_num_threads(1)

# 20 Garnets: |X| from 2 to 40, |A| from 2 to 5, branching from 1 to 4.
GARNET_SPECS = [
    (2 + (7 * i) % 39, 2 + i % 4, 1 + i % 4, 1000 + i) for i in range(20)
]


def garnet_id(spec: tuple[int, int, int, int]) -> str:
    x, a, b, seed = spec
    return f"X{x}-A{a}-b{min(b, x)}-s{seed}"


@pytest.fixture(params=GARNET_SPECS, ids=garnet_id)
def garnet(request) -> FiniteMDP:
    x, a, b, seed = request.param
    return FiniteMDP.garnet(x, a, branching=min(b, x), seed=seed)


def random_policy(mdp: FiniteMDP, seed: int, concentration: float = 1.0) -> torch.Tensor:
    """A full-support random policy (rows drawn from a Dirichlet)."""
    g = torch.Generator().manual_seed(seed)
    logits = torch.randn(mdp.n_states, mdp.n_actions, generator=g, dtype=torch.float64)
    return torch.softmax(logits / concentration, -1)
