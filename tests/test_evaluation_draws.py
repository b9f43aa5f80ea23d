"""benchmarks/evaluation_draws.py: a fixed policy replayed on a seed's evaluations under the
recipes' evaluator and the peers'."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch
from tensordict.nn import TensorDictModule

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import evaluation_draws  # noqa: E402


class _Zero(torch.nn.Module):
    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return torch.zeros(observation.shape[:-1] + (1,))


def test_on_pendulum_both_evaluators_play_the_same_starts_at_every_evaluation():
    """Both seed env i with 10000 + 10·seed + i and play each env's next start per
    evaluation (before 2026-12-22 the recipes' evaluator skipped every other start)."""
    actor = TensorDictModule(_Zero(), ["observation"], ["action"])
    draws = evaluation_draws.replay(actor, "Pendulum-v1", seed=8, evaluations=4, max_steps=200)
    assert draws["ours"] == pytest.approx(draws["peers"], abs=1e-5)
    assert len({round(v, 3) for v in draws["ours"]}) == 4  # four different sets of starts


def test_on_cartpole_episodes_of_different_lengths_do_not_shift_the_next_starts():
    """A copy that falls early is reset and plays an ignored episode; the next evaluation
    still starts from the env's next start, as the peers' evaluator does."""
    import numpy as np
    from common import ProtocolEvaluator

    from torchrl_mirror.envs import make_env
    from torchrl_mirror.models import make_actor
    from torchrl_mirror.training.evaluation import evaluation_seed, make_evaluator

    torch.manual_seed(1)
    env = make_env("CartPole-v1", 1, seed=0)
    actor = make_actor(4, env.action_spec_unbatched, [16], "tanh")
    ours = make_evaluator(actor, "CartPole-v1", 10, 500, seed=evaluation_seed(3, 10))
    peers = ProtocolEvaluator("CartPole-v1", 3, 10)
    act = evaluation_draws.numpy_policy(actor)
    ours_returns = [ours() for _ in range(4)]
    peers_returns = [peers(lambda obs: int(np.argmax(act(obs)))) for _ in range(4)]
    assert ours_returns == pytest.approx(peers_returns, abs=1e-9)
    assert len(set(ours_returns)) > 1  # CartPole's return is its length: they differ


def test_the_table_bolds_evaluations_below_the_threshold_and_counts_them():
    records = [{"train_seed": 0, "seed": s, "final_policy_return": -150.0,
                "ours": [-300.0, last], "peers": [-300.0, -120.0]}
               for s, last in ((7, -199.0), (8, -244.0))]
    meta = {"date": "2026-12-22", "commit": "abc", "command": "x"}
    text = evaluation_draws.markdown(records, meta, -200.0)
    assert "| 0 (-150.0) | -199 / -120 | **-244** / -120 |" in text
    assert "Recipes' evaluator: 3 of 4 evaluations below -200" in text
    assert "Peers' evaluator: 2 of 4 evaluations below -200" in text
