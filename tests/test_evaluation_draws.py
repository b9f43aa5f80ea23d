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


def test_on_pendulum_the_recipes_evaluation_k_plays_the_peers_start_2k_minus_1():
    """Both evaluators seed env i with 10000 + 10·seed + i; the recipes' also resets each
    copy when its 200-step episode ends, so it skips every other start."""
    actor = TensorDictModule(_Zero(), ["observation"], ["action"])
    draws = evaluation_draws.replay(actor, "Pendulum-v1", seed=8, evaluations=3, max_steps=200)
    ours, peers = draws["ours"], draws["peers"]
    assert ours[0] == pytest.approx(peers[0], abs=1e-5)  # the first evaluation: the same
    assert ours[1] == pytest.approx(peers[2], abs=1e-5)  # start 3, not start 2
    assert abs(ours[1] - peers[1]) > 1.0


def test_the_table_bolds_evaluations_below_the_threshold_and_counts_them():
    records = [{"train_seed": 0, "seed": s, "final_policy_return": -150.0,
                "ours": [-300.0, last], "peers": [-300.0, -120.0]}
               for s, last in ((7, -199.0), (8, -244.0))]
    meta = {"date": "2026-12-22", "commit": "abc", "command": "x"}
    text = evaluation_draws.markdown(records, meta, -200.0)
    assert "| 0 (-150.0) | -199 / -120 | **-244** / -120 |" in text
    assert "Recipes' evaluator: 3 of 4 evaluations below -200" in text
    assert "Peers' evaluator: 2 of 4 evaluations below -200" in text
