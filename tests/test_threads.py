"""torchrl_mirror.training.threads: the update phase's torch threads."""

import pytest
import torch
from omegaconf import OmegaConf

from torchrl_mirror.training import (
    available_cores,
    hydra_jobs_side_by_side,
    resumed_update_threads,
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


def test_update_threads_auto_gives_a_run_every_core_and_a_parallel_job_its_own():
    assert update_threads("auto", threads=1) == available_cores()
    assert update_threads("auto", threads=3, side_by_side=True) == 3
    assert update_threads(0, threads=1, side_by_side=True) == available_cores()  # as asked


@pytest.mark.parametrize(("mode", "launcher", "side_by_side"), [
    ("RUN", {"_target_": "hydra._internal.core_plugins.basic_launcher.BasicLauncher"}, False),
    ("MULTIRUN", {"_target_": "hydra._internal.core_plugins.basic_launcher.BasicLauncher"},
     False),  # one job after another
    ("MULTIRUN", {"_target_": "hydra_plugins.hydra_joblib_launcher.joblib_launcher."
                              "JoblibLauncher", "n_jobs": -1}, True),
    ("MULTIRUN", {"_target_": "hydra_plugins.hydra_joblib_launcher.joblib_launcher."
                              "JoblibLauncher", "n_jobs": 1}, False),
    ("MULTIRUN", {"_target_": "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher"},
     True),
])
def test_hydra_jobs_side_by_side_reads_the_run_mode_and_the_launcher(mode, launcher,
                                                                     side_by_side):
    from hydra.types import RunMode

    hydra_cfg = OmegaConf.create({"mode": mode, "launcher": launcher})
    assert hydra_jobs_side_by_side(hydra_cfg) is side_by_side
    as_hydra_has_it = {"mode": RunMode[mode], "launcher": launcher}  # the enum, not its name
    assert hydra_jobs_side_by_side(as_hydra_has_it) is side_by_side
    assert not hydra_jobs_side_by_side()  # the tests' process runs no Hydra app


def test_a_resume_under_auto_keeps_the_saved_count_and_says_so(capsys):
    assert resumed_update_threads("auto", 2, 1) == 1
    assert capsys.readouterr().out == ("resume: update_threads=auto keeps the checkpoint's "
                                       "run's 1 update thread(s)\n")
    assert resumed_update_threads(3, 3, 1) == 3  # an explicit count wins, with a warning
    assert "the resumed run is not the uninterrupted one bit for bit" in capsys.readouterr().out
    assert resumed_update_threads("auto", 2, None) == 2  # a checkpoint from before the key
    assert resumed_update_threads(None, 1, 1) == 1 and capsys.readouterr().out == ""


@pytest.mark.parametrize("bad", [-1, "2", 2.0, False, "Auto"])
def test_update_threads_refuses_anything_else_with_its_name(bad):
    with pytest.raises(ValueError, match=r"^update_threads: must be null \(as threads\), 0 "):
        update_threads(bad, threads=1)
