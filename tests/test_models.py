"""torchrl_mirror.models from the outside: the Gaussian policy's two scale forms."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, OneHot

from torchrl_mirror.models import SCALES, make_actor

BOX = Bounded(-2.0, 2.0, shape=(2,))


def _scale(actor, obs: torch.Tensor) -> torch.Tensor:
    return actor(TensorDict({"observation": obs}, obs.shape[:1]))["scale"]


@pytest.mark.parametrize("initial_log_std", [0.0, -0.7])
def test_state_dependent_scale_starts_at_the_initial_std_and_varies_with_the_state(
        initial_log_std):
    torch.manual_seed(0)
    actor = make_actor(3, BOX, [16], scale="state_dependent", initial_log_std=initial_log_std)
    obs = torch.randn(5, 3)
    last = [m for m in actor.modules() if isinstance(m, torch.nn.Linear)][-1]
    scale = _scale(actor, obs)
    assert scale.shape == (5, 2)
    assert scale.std(0).min() > 1e-4  # the MLP's second half moves σ with the state
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
    torch.testing.assert_close(_scale(actor, obs), torch.full((5, 2), math.exp(initial_log_std)),
                               rtol=1e-6, atol=1e-6)


def test_state_dependent_scale_gets_the_gradient_of_the_log_prob():
    torch.manual_seed(0)
    actor = make_actor(3, BOX, [16], scale="state_dependent")
    td = actor(TensorDict({"observation": torch.randn(8, 3)}, [8]))
    dist = actor.get_dist(td)
    dist.log_prob(td["action"].detach()).sum().backward()
    last = [m for m in actor.modules() if isinstance(m, torch.nn.Linear)][-1]
    assert last.weight.grad[2:].abs().sum() > 0  # the rows that write σ


def test_state_independent_scale_ignores_the_state():
    actor = make_actor(3, BOX, [16], initial_log_std=-0.7)
    scale = _scale(actor, torch.randn(5, 3))
    torch.testing.assert_close(scale, torch.full((5, 2), math.exp(-0.7)))


def test_an_unknown_scale_is_named():
    with pytest.raises(ValueError, match=r"scale must be one of \['state_independent', "
                                         r"'state_dependent'\], got 'wide'"):
        make_actor(3, BOX, scale="wide")
    assert SCALES == ("state_independent", "state_dependent")
    make_actor(3, OneHot(2), scale="state_dependent")  # discrete policies ignore it
