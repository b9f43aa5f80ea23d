"""torchrl_mirror.training.threads: the update phase's torch threads."""

import pytest
import torch

from torchrl_mirror.training import (
    available_cores,
    hydra_multirun,
    torch_threads,
    update_threads,
)


def test_torch_threads_sets_the_count_for_the_block_and_restores_it():
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        with torch_threads(2):
            assert torch.get_num_threads() == 2
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)


def test_torch_threads_restores_the_count_when_the_block_raises():
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        with pytest.raises(RuntimeError, match="boom"), torch_threads(2):
            raise RuntimeError("boom")
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_torch_threads_refuses_a_count_below_one(bad):
    message = f"torch_threads: n must be an integer ≥ 1, got {bad!r}"
    with pytest.raises(ValueError, match=message), torch_threads(bad):
        pass


def test_update_threads_resolves_null_zero_and_a_count():
    assert update_threads(None, threads=3) == 3  # as the collection
    assert update_threads(0, threads=1) == available_cores() >= 1
    assert update_threads(5, threads=1) == 5


def test_update_threads_auto_gives_a_lone_run_every_core_and_a_multirun_job_its_own():
    assert update_threads("auto", threads=1) == available_cores()
    assert update_threads("auto", threads=3, side_by_side=True) == 3
    assert update_threads(0, threads=1, side_by_side=True) == available_cores()  # as asked
    assert not hydra_multirun()  # no Hydra app runs in the tests' process


@pytest.mark.parametrize("bad", [-1, "2", 2.0, False, "Auto"])
def test_update_threads_refuses_anything_else_with_its_name(bad):
    with pytest.raises(ValueError, match=r"^update_threads: must be null \(as threads\), 0 "):
        update_threads(bad, threads=1)
