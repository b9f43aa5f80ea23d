"""progress_lr_decay: the rate follows the run's progress (all workers' frames), not the
optimizer's own step count."""

import pytest
import torch

from torchrl_mirror.optim import LR_SCHEDULES, progress_lr_decay


def _sgd(lr: float = 0.1) -> torch.optim.Optimizer:
    return torch.optim.SGD([torch.nn.Parameter(torch.zeros(2))], lr=lr)


def test_linear_rate_is_lr0_times_one_minus_progress_whatever_the_step_count():
    opt, done = _sgd(0.1), {"frames": 0}
    decay = progress_lr_decay(opt, lambda: done["frames"] / 1000)
    assert opt.param_groups[0]["lr"] == pytest.approx(0.1, abs=1e-12)
    for frames, steps in ((100, 1), (700, 5), (700, 1), (1000, 1), (1300, 1)):
        done["frames"] = frames
        for _ in range(steps):  # more steps at the same progress change nothing
            decay.step()
        expected = 0.1 * max(0.0, 1 - frames / 1000)
        assert opt.param_groups[0]["lr"] == pytest.approx(expected, abs=1e-12)


def test_a_new_decay_starts_at_the_current_progress_as_a_resumed_run_does():
    opt = _sgd(0.2)
    progress_lr_decay(opt, lambda: 0.75)
    assert opt.param_groups[0]["lr"] == pytest.approx(0.05, abs=1e-12)


def test_constant_keeps_the_rate():
    opt = _sgd(0.1)
    decay = progress_lr_decay(opt, lambda: 0.9, "constant")
    decay.step()
    assert opt.param_groups[0]["lr"] == 0.1


def test_a_step_takes_the_decayed_rate():
    w = torch.nn.Parameter(torch.ones(1))
    opt = torch.optim.SGD([w], lr=1.0)
    decay = progress_lr_decay(opt, lambda: 0.5)
    w.grad = torch.ones(1)
    opt.step()
    decay.step()
    assert float(w) == pytest.approx(0.5, abs=1e-12)  # 1 − grad · lr₀ · (1 − 0.5)


def test_unknown_schedule_names_the_setting():
    with pytest.raises(ValueError, match=r"optim.lr_schedule must be one of .*'cosine'"):
        progress_lr_decay(_sgd(), lambda: 0.0, "cosine")
    assert LR_SCHEDULES == ("constant", "linear")


def test_a_resumed_optimizer_with_a_new_rate_decays_from_the_new_rate():
    """A checkpoint saved under a decay carries ``initial_lr``; load_optimizer_state drops
    it, so the resumed run's decay starts from its own lr, not the saved one's."""
    from torchrl_mirror.optim import load_optimizer_state

    w = torch.nn.Parameter(torch.ones(2))
    old = torch.optim.Adam([w], lr=0.1)
    progress_lr_decay(old, lambda: 0.5)
    assert old.state_dict()["param_groups"][0]["initial_lr"] == 0.1
    new = torch.optim.Adam([w], lr=0.02)  # the resumed run's setting
    load_optimizer_state(new, old.state_dict())
    assert "initial_lr" not in new.param_groups[0]
    progress_lr_decay(new, lambda: 0.5)
    assert new.param_groups[0]["lr"] == pytest.approx(0.01, abs=1e-12)
