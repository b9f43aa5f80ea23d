"""The benchmark protocol's arithmetic on synthetic curves, and the peers' evaluation."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks" / "peers"))
import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from common import EVAL_SEED_OFFSET, ProtocolEvaluator  # noqa: E402
from protocol import (  # noqa: E402
    bootstrap_ci,
    first_and_stable,
    iqm,
    median,
    missing_as,
    recorded_command,
)


def test_first_and_stable_thresholds():
    curve = [(0, 10), (5000, 480), (10000, 470), (15000, 476), (20000, 500)]
    assert first_and_stable(curve, 475) == (5000, 15000)
    assert first_and_stable(curve, 600) == (None, None)
    assert first_and_stable([(0, 500), (5000, 500)], 475) == (0, 0)
    assert first_and_stable([(0, 500), (5000, 100)], 475) == (0, None)


def test_aggregates():
    assert median([3, 1, 2]) == 2 and median([4, 1, 2, 3]) == 2.5
    assert iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(4.5)
    assert missing_as([None, 10.0], 99) == [99.0, 10.0]
    lo, hi = bootstrap_ci([5.0] * 10)
    assert lo == hi == 5.0
    lo, hi = bootstrap_ci(list(range(100)), seed=1)
    assert lo < median(list(range(100))) < hi and hi - lo < 30


def test_recorded_command_drops_the_output_folder_and_keeps_the_rest():
    assert (recorded_command("x.py", ["--quick", "--out", "/tmp/r", "--envs=a"])
            == "bash .ci/venv python benchmarks/x.py --quick --envs=a")
    assert recorded_command("x.py", ["--out=/tmp/r"]) == "bash .ci/venv python benchmarks/x.py"
    assert recorded_command("x.py", []) == "bash .ci/venv python benchmarks/x.py"


def _episode_return(env, obs, act) -> float:
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        total, done = total + float(reward), terminated or truncated
    return total


def test_peer_evaluation_seeds_each_env_once_then_plays_new_starts():
    """Env i is seeded seed + 10000 + i at the first evaluation only, so the second
    evaluation plays each env's next start, as the recipes' evaluation envs do."""
    act = lambda obs: np.array([0.5 * obs[2]], dtype=np.float32)  # noqa: E731
    evaluator = ProtocolEvaluator("Pendulum-v1", seed=3, episodes=4)
    first, second = evaluator(act), evaluator(act)
    evaluator.close()
    first_by_hand, second_by_hand = [], []
    for i in range(4):
        env = gym.make("Pendulum-v1")
        first_by_hand.append(_episode_return(env, env.reset(seed=3 + EVAL_SEED_OFFSET + i)[0],
                                             act))
        second_by_hand.append(_episode_return(env, env.reset()[0], act))  # no new seed
    assert first == pytest.approx(np.mean(first_by_hand), abs=1e-9)
    assert second == pytest.approx(np.mean(second_by_hand), abs=1e-9)
    assert abs(first - second) > 1.0  # new starts, not the first ones again


def test_recipe_summary_names_the_run_that_failed_with_its_error():
    from protocol import recipe_summary

    root = Path(__file__).resolve().parents[1]
    with pytest.raises(RuntimeError, match="^trpo bad run failed:\n.*optim.max_kl"):
        recipe_summary(root / "recipes" / "trpo" / "train.py", ["optim.max_kl=-1"],
                       cwd=root, label="trpo bad")
