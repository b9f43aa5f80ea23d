"""WorkerPool reports a worker's exception by rank and reason, pauses and stops workers;
shared optimizer statistics written by a worker are seen by the parent."""

from __future__ import annotations

import time

import pytest
import torch
import torch.multiprocessing as mp

from torchrl_mirror.optim import make_optimizer
from torchrl_mirror.training import WorkerError, WorkerPool

pytestmark = pytest.mark.slow  # Hogwild worker processes: slow tier


def _raise_at_rank_one(rank, control, counter):
    while control.checkpoint():
        with counter.get_lock():
            counter.value += 1
        if rank == 1 and counter.value > 20:
            raise ValueError("boom")
        time.sleep(0.01)


def wait_until(condition, pool: WorkerPool, seconds: float = 60) -> None:
    """Poll ``condition`` (re-raising a worker's failure) until it holds; fail after
    ``seconds`` instead of hanging."""
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, f"not reached within {seconds} s"
        pool.raise_if_failed(timeout=0.1)


def _one_rmsprop_step(rank, control, model, optimizer):
    model.weight.grad = torch.ones_like(model.weight)
    optimizer.step()


def test_an_exception_in_a_worker_is_reported_with_its_rank_and_reason():
    counter = mp.get_context("spawn").Value("q", 0)
    pool = WorkerPool(_raise_at_rank_one, 2, args=(counter,))
    pool.start()
    try:
        with pytest.raises(WorkerError, match=r"worker 1 failed: ValueError: boom"):
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                pool.raise_if_failed(timeout=0.2)
    finally:
        pool.stop(timeout=5)
    assert pool.all_finished()


def test_paused_workers_do_not_advance():
    counter = mp.get_context("spawn").Value("q", 0)
    pool = WorkerPool(_raise_at_rank_one, 1, args=(counter,))  # rank 0 never raises
    pool.start()
    try:
        wait_until(lambda: counter.value >= 5, pool)
        with pool.paused():
            frozen = counter.value
            time.sleep(0.3)
            assert counter.value == frozen
        time.sleep(0.3)
        assert counter.value > frozen
    finally:
        pool.stop(timeout=5)


def test_shared_rmsprop_statistics_written_by_a_worker_are_seen_by_the_parent():
    model = torch.nn.Linear(2, 1, bias=False)
    model.share_memory()
    optimizer = make_optimizer("rmsprop", model.parameters(), lr=0.1)
    before = model.weight.detach().clone()
    (state,) = optimizer.state.values()
    assert torch.equal(state["square_avg"], torch.zeros(1, 2))
    pool = WorkerPool(_one_rmsprop_step, 1, args=(model, optimizer))
    pool.start()
    try:
        wait_until(pool.all_finished, pool)
    finally:
        pool.stop(timeout=5)
    pool.raise_if_failed()
    assert torch.allclose(state["square_avg"], torch.full((1, 2), 0.01))  # (1 − α) · 1²
    assert not torch.equal(model.weight.detach(), before)  # the shared parameters moved
