"""recipes/evaluate.py: a saved policy, evaluated on as many seeded episodes as asked.

The runs it evaluates train in this process (``run_in_process``), and ``evaluate.main``
runs in it too; one test starts the script itself for the command-line contract."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import math
from pathlib import Path
from types import SimpleNamespace

import pytest
from recipe_cli import RECIPES, cli, run_in_process

EVALUATE = RECIPES / "evaluate.py"
_spec = importlib.util.spec_from_file_location("recipes_evaluate", EVALUATE)
evaluate_script = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(evaluate_script)


def train(recipe: str, run_dir: Path, *overrides: str) -> Path:
    code, stderr = run_in_process(recipe, run_dir, "logger.backend=none", *overrides)
    assert code == 0, stderr[-2000:]
    return run_dir


def evaluate(*args: str) -> SimpleNamespace:
    """``evaluate.main(args)`` in this process: its exit status, stdout and stderr."""
    out, err, code = io.StringIO(), io.StringIO(), 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            evaluate_script.main(list(args))
        except SystemExit as exit_:
            code = exit_.code
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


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


def test_one_episode_has_a_null_standard_error_in_strict_json(cartpole_run):
    proc = evaluate(str(cartpole_run / "checkpoints"), "--episodes", "1")
    assert proc.returncode == 0, proc.stderr[-2000:]

    def refuse(constant):
        raise AssertionError(f"{constant} is not JSON")

    result = json.loads(proc.stdout.strip().splitlines()[-1], parse_constant=refuse)
    assert result["stderr"] is None and len(result["returns"]) == 1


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
    (["--max-steps", "-5"], "error: --max-steps: must be ≥ 1, got -5"),  # was a mean of 0
    (["--max-steps", "0"], "error: --max-steps: must be ≥ 1, got 0"),  # was the default
    (["--seed", "-3"], "error: --seed: must be ≥ 0, got -3"),
    (["--threads", "0"], "error: --threads: must be ≥ 1, got 0"),
])
def test_bad_arguments_stop_with_one_line(cartpole_run, args, message):
    proc = evaluate(str(cartpole_run / "checkpoints"), *args)
    assert proc.returncode == 2 and proc.stderr.strip().splitlines()[-1] == message


KEYS = ("error: --override: env.KEY=VALUE with KEY one of ['backend', 'grayscale', "
        "'normalize', 'emulator_threads', 'physics', 'repeat_action_probability'], ")


@pytest.mark.parametrize("override,message", [
    ("env.id=ALE/Pong-v5", KEYS + "got 'env.id=ALE/Pong-v5'"),
    ("backend=gymnasium", KEYS + "got 'backend=gymnasium'"),
    ("env.backend", KEYS + "got 'env.backend'"),
    ("env.backend=ale_vector",  # make_env's own refusal, as one line
     "error: env.backend=ale_vector serves ALE ids (ALE/...), got 'CartPole-v1'"),
    ("env.backend=", KEYS + "got 'env.backend='"),
    ("env.backend=emulator", "error: env.backend must be one of ['gymnasium', 'ale_vector'], "
     "got 'emulator'"),
    ("env.repeat_action_probability=1.5",
     "error: --override: env.repeat_action_probability must be a number in [0, 1], got 1.5"),
    ("env.repeat_action_probability=true",
     "error: --override: env.repeat_action_probability must be a number in [0, 1], got True"),
    ("env.repeat_action_probability=0",
     "error: --override: env.repeat_action_probability is for ALE ids, got CartPole-v1"),
])
def test_a_bad_override_stops_with_one_line_naming_it(cartpole_run, override, message):
    proc = evaluate(str(cartpole_run / "checkpoints"), "--override", override)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.strip() == message


def test_override_values_are_read_as_yaml():
    assert evaluate_script.parse_overrides([
        "env.backend=ale_vector", "env.emulator_threads=1", "env.physics=null"]) == {
        "backend": "ale_vector", "emulator_threads": 1, "physics": None}


def test_the_overrides_reach_the_env_the_policy_is_scored_on(cartpole_run, monkeypatch):
    """make_env gets the overridden settings, the others as the run trained them."""
    seen = {}

    def make_env(env_id, num_envs, **options):
        seen.update(options, env_id=env_id)
        raise RuntimeError("built")

    monkeypatch.setattr(evaluate_script, "make_env", make_env)
    with pytest.raises(RuntimeError, match="built"):
        evaluate_script.evaluate(str(cartpole_run / "checkpoints"), 2, None, 0, None,
                                 ["env.backend=ale_vector", "env.normalize=bounds"])
    assert seen["env_id"] == "CartPole-v1"
    assert seen["backend"] == "ale_vector" and seen["normalize"] == "bounds"


def test_an_override_to_the_trained_value_changes_nothing_and_is_recorded(cartpole_run):
    plain = json.loads(evaluate(str(cartpole_run / "checkpoints"), "--episodes", "3")
                       .stdout.strip().splitlines()[-1])
    same = json.loads(evaluate(str(cartpole_run / "checkpoints"), "--episodes", "3",
                               "--override", "env.backend=gymnasium")
                      .stdout.strip().splitlines()[-1])
    assert "overrides" not in plain and same.pop("overrides") == {"env.backend": "gymnasium"}
    assert same == plain


def test_a_missing_checkpoint_is_named_by_the_command_line(tmp_path):
    proc = cli(EVALUATE, str(tmp_path / "nope.pt"))
    assert proc.returncode == 2 and proc.stdout == ""
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith(f"error: checkpoint: no such checkpoint {str(tmp_path / 'nope.pt')!r}")
