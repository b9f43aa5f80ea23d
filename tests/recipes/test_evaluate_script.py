"""recipes/evaluate.py: a saved policy, evaluated on as many seeded episodes as asked."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EVALUATE = ROOT / "recipes" / "evaluate.py"


def train(recipe: str, run_dir: Path, *overrides: str) -> Path:
    proc = subprocess.run([sys.executable, str(ROOT / "recipes" / recipe / "train.py"),
                           f"hydra.run.dir={run_dir}", "logger.backend=none", *overrides],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return run_dir


def evaluate(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(EVALUATE), *args], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)


@pytest.fixture(scope="module")
def cartpole_run(tmp_path_factory) -> Path:
    return train("trpo", tmp_path_factory.mktemp("trpo") / "run", "collector.total_frames=2048",
                 "env.num_envs=8", "collector.frames_per_batch=1024", "eval.episodes=2")


def test_a_checkpoint_is_evaluated_on_seeded_episodes_with_its_standard_error(cartpole_run):
    latest = sorted((cartpole_run / "checkpoints").glob("*.pt"))[-1]
    proc = evaluate(str(cartpole_run / "checkpoints"), "--episodes", "6", "--policy", "sample")
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["checkpoint"].endswith("checkpoints") and result["frames"] == 2048
    assert result["env"] == "CartPole-v1" and result["policy"] == "sample"
    returns = result["returns"]
    assert len(returns) == 6 and all(8 <= r <= 500 for r in returns)  # CartPole's range
    mean = sum(returns) / 6
    assert result["mean"] == pytest.approx(mean, abs=1e-12)
    sd = math.sqrt(sum((r - mean) ** 2 for r in returns) / 5)
    assert result["stderr"] == pytest.approx(sd / math.sqrt(6), abs=1e-12)
    again = json.loads(evaluate(str(latest), "--episodes", "6", "--policy", "sample")
                       .stdout.strip().splitlines()[-1])
    assert again["returns"] == returns  # the folder means its latest file; seeded episodes


def test_the_exact_average_reward_of_a_finite_mdp_policy_matches_the_run(tmp_path):
    run = train("reps", tmp_path / "run", "--config-name", "config_riverswim",
                "collector.total_frames=4096")
    summary = json.loads((run / "summary.json").read_text())
    result = json.loads(evaluate(str(run / "checkpoints")).stdout.strip().splitlines()[-1])
    assert result["policy"] == "exact"
    assert result["mean"] == pytest.approx(summary["final_eval_return"], abs=1e-12)


@pytest.mark.parametrize("args,message", [
    (["--policy", "greedy"], "error: --policy: one of ['mode', 'sample'], got 'greedy'"),
    (["--episodes", "0"], "error: --episodes: must be ≥ 1, got 0"),
])
def test_bad_arguments_stop_with_one_line(cartpole_run, args, message):
    proc = evaluate(str(cartpole_run / "checkpoints"), *args)
    assert proc.returncode == 2 and proc.stderr.strip().splitlines()[-1] == message


def test_a_missing_checkpoint_is_named(tmp_path):
    proc = evaluate(str(tmp_path / "nope.pt"))
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("error: checkpoint: no such checkpoint")
