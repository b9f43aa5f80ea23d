"""MaxKLSchedule: TRPO's bound δ as a function of the run's progress."""

from __future__ import annotations

import pytest

from torchrl_mirror.optim import MaxKLSchedule


def test_linear_goes_from_initial_to_final_and_stays_there():
    schedule = MaxKLSchedule(0.02, final=0.005, kind="linear")
    assert schedule(0.0) == 0.02
    assert schedule(0.25) == pytest.approx(0.02 - 0.015 / 4, abs=1e-15)
    assert schedule(1.0) == pytest.approx(0.005, abs=1e-15)
    assert schedule(3.0) == schedule(1.0) and schedule(-1.0) == 0.02  # clipped to [0, 1]
    rising = MaxKLSchedule(0.001, final=0.01, kind="linear")  # annealing up is allowed too
    assert rising(0.5) == pytest.approx(0.0055, abs=1e-15)


def test_constant_ignores_progress_and_final():
    assert MaxKLSchedule(0.01)(0.9) == 0.01
    assert MaxKLSchedule(0.01, final=0.5)(1.0) == 0.01


@pytest.mark.parametrize("args,message", [
    (dict(initial=0.01, kind="cosine"), "max_kl schedule must be one of ['constant', 'linear']"),
    (dict(initial=0.0), "max_kl must be a finite number > 0, got 0.0"),
    (dict(initial=float("nan")), "max_kl must be a finite number > 0, got nan"),
    (dict(initial=0.01, kind="linear"), "max_kl_final must be a finite number > 0"),
    (dict(initial=0.01, final=-1.0, kind="linear"), "max_kl_final must be a finite number > 0"),
])
def test_bad_settings_raise_one_line_naming_them(args, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        MaxKLSchedule(**args)
