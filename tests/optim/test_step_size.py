"""ProximalStepSize: MDPO's annealed t_k and the penalty 1/t_k it writes into D_C."""

from __future__ import annotations

import pytest
import torch
from tensordict.nn import TensorDictModule
from torchrl.modules import ProbabilisticActor

from torchrl_mirror.objectives import ConditionalDivergenceLoss
from torchrl_mirror.optim import ProximalStepSize


def test_linear_schedule_anneals_from_t0_to_t0_over_k():
    schedule = ProximalStepSize(iterations=10, initial=2.0)
    steps = [schedule(k) for k in range(1, 11)]
    assert steps[0] == 2.0 and steps[-1] == pytest.approx(2.0 / 10, abs=1e-12)
    assert all(a > b for a, b in zip(steps, steps[1:], strict=False))  # strictly decreasing
    assert [schedule.penalty(k) for k in (1, 10)] == pytest.approx([0.5, 5.0], abs=1e-12)
    assert schedule(11) == schedule(10)  # past K it keeps t_K


def test_a_floor_stops_the_annealing_and_bounds_the_penalty():
    paper = ProximalStepSize(iterations=10, initial=2.0)
    floored = ProximalStepSize(iterations=10, initial=2.0, floor=0.7)
    for k in range(1, 12):
        assert floored(k) == max(paper(k), 0.7)  # the paper's t_k until it reaches t_min
    assert floored(10) == 0.7 and floored.penalty(10) == pytest.approx(1 / 0.7, abs=1e-12)
    assert [floored(k) for k in (1, 2)] == [paper(1), paper(2)] == [2.0, 1.8]
    assert ProximalStepSize(iterations=10, initial=2.0, floor=0.0)(10) == paper(10)


def test_constant_schedule_keeps_t0():
    schedule = ProximalStepSize(iterations=3, initial=0.5, kind="constant")
    assert [schedule(k) for k in (1, 2, 3, 50)] == [0.5] * 4


def test_apply_writes_the_penalty_into_the_divergence_coefficient():
    logits = TensorDictModule(torch.nn.Linear(3, 2), ["observation"], ["logits"])
    actor = ProbabilisticActor(logits, in_keys=["logits"],
                               distribution_class=torch.distributions.Categorical)
    divergence = ConditionalDivergenceLoss(actor, coeff=1.0)
    schedule = ProximalStepSize(iterations=4)
    assert schedule.apply(divergence, 3) == 2.0
    assert divergence.coeff.item() == 2.0 and "coeff" in dict(divergence.named_buffers())


@pytest.mark.parametrize("kwargs,message", [
    ({"iterations": 0}, "iterations must be an integer ≥ 1, got 0"),
    ({"iterations": 2.5}, "iterations must be an integer ≥ 1, got 2.5"),
    ({"iterations": 5, "initial": 0.0},
     "initial step size must be a positive finite number, got 0.0"),
    ({"iterations": 5, "initial": float("nan")},
     "initial step size must be a positive finite number, got nan"),
    ({"iterations": 5, "kind": "cosine"},
     "step-size kind must be one of ('linear', 'constant'), got 'cosine'"),
    ({"iterations": 5, "initial": 1.0, "floor": 1.5},
     "step-size floor must be in [0, initial = 1.0], got 1.5"),
    ({"iterations": 5, "floor": -0.1}, "step-size floor must be in [0, initial = 1.0], got -0.1"),
    ({"iterations": 5, "floor": float("nan")},
     "step-size floor must be in [0, initial = 1.0], got nan"),
])
def test_bad_settings_are_named(kwargs, message):
    with pytest.raises(ValueError) as err:
        ProximalStepSize(**kwargs)
    assert str(err.value) == message


def test_iterations_start_at_one():
    with pytest.raises(ValueError, match="iteration k starts at 1, got 0"):
        ProximalStepSize(iterations=3)(0)
