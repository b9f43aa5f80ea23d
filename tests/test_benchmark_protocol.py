"""The benchmark protocol's arithmetic on synthetic curves, and the peers' evaluation."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks" / "peers"))
import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from common import ProtocolEvaluator, evaluation_seed  # noqa: E402
from protocol import (  # noqa: E402
    bootstrap_ci,
    first_and_stable,
    iqm,
    median,
    missing_as,
    paired_rounds,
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


def test_paired_rounds_compares_each_case_with_the_baseline_of_its_own_round(capsys):
    # a machine that slows down by half over the rounds: the ratios see none of it
    order = []

    def measure(case, r):
        order.append((case, r))
        return {"case": case, "fps": {"base": 100.0, "fast": 180.0}[case] / (1 + r)}

    out = paired_rounds(["base", "fast"], measure, 3, baseline="base")
    assert order == [("base", 0), ("fast", 0), ("base", 1), ("fast", 1), ("base", 2),
                     ("fast", 2)]
    assert out["ratios"] == {"fast": pytest.approx([1.8, 1.8, 1.8], abs=1e-12)}
    assert out["median_ratios"]["fast"] == pytest.approx(1.8, abs=1e-12)
    assert out["median_fps"] == {"base": 50.0, "fast": 90.0}
    assert [run["case"] for run in out["runs"]] == [case for case, _ in order]
    assert "round 2: fast 60 frames/s" in capsys.readouterr().out
    with pytest.raises(ValueError, match="the baseline 'slow' is not among the cases"):
        paired_rounds(["base"], measure, 1, baseline="slow")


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
    """Env i is seeded 10000 + 4·seed + i by a reset when the evaluator is made (as
    TorchRL's set_seed does), so every evaluation plays each env's next start."""
    act = lambda obs: np.array([0.5 * obs[2]], dtype=np.float32)  # noqa: E731
    evaluator = ProtocolEvaluator("Pendulum-v1", seed=3, episodes=4)
    first, second = evaluator(act), evaluator(act)
    evaluator.close()
    first_by_hand, second_by_hand = [], []
    for i in range(4):
        env = gym.make("Pendulum-v1")
        env.reset(seed=10_000 + 4 * 3 + i)
        first_by_hand.append(_episode_return(env, env.reset()[0], act))
        second_by_hand.append(_episode_return(env, env.reset()[0], act))  # no new seed
    assert first == pytest.approx(np.mean(first_by_hand), abs=1e-9)
    assert second == pytest.approx(np.mean(second_by_hand), abs=1e-9)
    assert abs(first - second) > 1.0  # new starts, not the first ones again


def test_runs_with_different_seeds_evaluate_on_disjoint_envs_in_recipes_and_peers_alike():
    from torchrl_mirror.training import evaluation_seed as recipes_evaluation_seed

    for episodes in (1, 4, 10):
        envs = [{evaluation_seed(s, episodes) + i for i in range(episodes)} for s in range(30)]
        assert all(not (a & b) for j, a in enumerate(envs) for b in envs[j + 1:])
        assert all(recipes_evaluation_seed(s, episodes) == evaluation_seed(s, episodes)
                   for s in range(30))
    with pytest.raises(ValueError, match="eval.episodes must be at least 1, got 0"):
        recipes_evaluation_seed(3, 0)


def test_a_recipe_evaluator_starts_from_the_same_episodes_as_the_peers_evaluator():
    """The recipes' make_evaluator(seed=evaluation_seed(s, n)) and the peers'
    ProtocolEvaluator(seed=s) give the same deterministic policy the same starts at the
    first evaluation: the same return. Later evaluations play new starts of the same seeded
    envs in both (the recipes' batched env also resets copies that finish early, so which
    starts come next can differ)."""
    import torch

    from torchrl_mirror.envs import make_env
    from torchrl_mirror.models import make_actor
    from torchrl_mirror.training import evaluation_seed as recipes_evaluation_seed
    from torchrl_mirror.training import make_evaluator

    weights = np.array([0.0, 0.0, 1.0, 0.0])  # push toward the lean: 30-60 steps, by start
    actor = make_actor(4, make_env("CartPole-v1", 1).action_spec_unbatched, [], "tanh")
    with torch.no_grad():
        linear = next(m for m in actor.modules() if isinstance(m, torch.nn.Linear))
        linear.weight.copy_(torch.tensor(np.stack([-weights, weights]) / 2))
        linear.bias.zero_()
    ours = make_evaluator(actor, "CartPole-v1", 6, 500, seed=recipes_evaluation_seed(7, 6))
    peers = ProtocolEvaluator("CartPole-v1", seed=7, episodes=6)
    act = lambda obs: int(weights @ obs > 0)  # noqa: E731  the same policy's mode
    first, second = peers(act), peers(act)
    peers.close()
    ours_first, ours_second = ours(), ours()
    assert ours_first == pytest.approx(first, abs=1e-9)
    assert 20 < first < 500 and second != first and ours_second != ours_first


@pytest.mark.slow  # 9 s on a 2-core AMD EPYC: keeps the fast tier under 5 minutes
def test_recipe_summary_names_the_run_that_failed_with_its_error():
    from protocol import recipe_summary

    root = Path(__file__).resolve().parents[1]
    with pytest.raises(RuntimeError, match="^trpo bad run failed:\n.*optim.max_kl"):
        recipe_summary(root / "recipes" / "trpo" / "train.py", ["optim.max_kl=-1"],
                       cwd=root, label="trpo bad")
