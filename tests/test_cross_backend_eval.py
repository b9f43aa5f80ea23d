"""benchmarks/cross_backend_eval.py: each run's final policy on both Atari backends."""

from __future__ import annotations

import importlib.util
import json
import math
import statistics
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "recipes"))
from recipe_cli import run_in_process  # noqa: E402

_spec = importlib.util.spec_from_file_location(
    "cross_backend_eval", ROOT / "benchmarks" / "cross_backend_eval.py")
xb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(xb)


def _fake_run(folder: Path, env: dict) -> Path:
    (folder / "checkpoints").mkdir(parents=True)
    torch.save({"config": {"env": env}, "actor": {}}, folder / "checkpoints" / "iteration_1.pt")
    return folder


@pytest.mark.parametrize("make,message", [
    (lambda d: d / "empty", "empty: no checkpoints/*.pt"),
    (lambda d: _fake_run(d / "cartpole", {"id": "CartPole-v1", "backend": "gymnasium"}),
     "iteration_1.pt: not an Atari run's checkpoint (an ALE env id and env.backend one of "
     "['ale_vector', 'gymnasium']), got env 'CartPole-v1'"),
])
def test_runs_it_cannot_score_are_refused_with_one_line_before_any_episode(
        tmp_path, capsys, make, message):
    run = make(tmp_path)
    with pytest.raises(SystemExit) as stop:
        xb.main([str(run), "--out", str(tmp_path / "out")])
    assert stop.value.code == 2 and not (tmp_path / "out").exists()
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("error: ") and line.endswith(message)


def test_neither_runs_nor_pooled_files_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        xb.main(["--out", str(tmp_path / "out")])
    assert stop.value.code == 2 and not (tmp_path / "out").exists()
    assert capsys.readouterr().err.strip() == (
        "error: runs: give run folders, or --pool-with files to analyse again")


def test_a_run_given_twice_or_two_games_are_refused(tmp_path):
    a = _fake_run(tmp_path / "a", {"id": "ALE/Breakout-v5", "backend": "ale_vector"})
    b = _fake_run(tmp_path / "b", {"id": "ALE/Pong-v5", "backend": "gymnasium"})
    with pytest.raises(ValueError, match="given twice"):
        xb.plan([a, a])
    with pytest.raises(ValueError, match=r"one env id, got \['ALE/Breakout-v5', 'ALE/Pong-v5'\]"):
        xb.plan([a, b])


def _earlier(path: Path, dirs: list[str], episodes: int = 2, seed: int = 20_000,
             **extra) -> Path:
    records = [{"dir": d, "checkpoint": f"{d}/checkpoints/x.pt", "trained_on": "gymnasium",
                "env": "ALE/Breakout-v5", "returns": {"ale_vector": [1.0, 2.0],
                                                      "gymnasium": [3.0, 4.0]}, **extra}
               for d in dirs]
    path.write_text(json.dumps({"episodes": episodes, "seed": seed, "records": records}))
    return path


def test_pooled_records_keep_their_source_and_must_be_new_and_alike(tmp_path):
    first = _earlier(tmp_path / "first.json", [str(tmp_path / "g0")])
    second = _earlier(tmp_path / "second.json", [str(tmp_path / "g1"), str(tmp_path / "g2")])
    (a, b, c) = xb.pooled([first, second], [], 2, 20_000)
    assert a["pooled_from"] == str(first) and b["pooled_from"] == c["pooled_from"] == str(second)
    assert a["returns"]["gymnasium"] == [3.0, 4.0]
    third = _earlier(tmp_path / "third.json", [str(tmp_path / "g3")], pooled_from="older.json")
    (d,) = xb.pooled([third], [], 2, 20_000)
    assert d["pooled_from"] == "older.json"  # a record pooled before keeps its first source
    with pytest.raises(ValueError, match=r"scored 2 episodes seeded 20000, this run 64"):
        xb.pooled([first], [], 64, 20_000)
    with pytest.raises(ValueError, match=r"repeats the run .*g0"):
        xb.pooled([first], [{"dir": str(tmp_path / "g0")}], 2, 20_000)
    with pytest.raises(ValueError, match=r"repeats the run .*g0"):
        xb.pooled([first, first], [], 2, 20_000)
    with pytest.raises(ValueError, match=r"--pool-with: cannot read .*nope.json"):
        xb.pooled([tmp_path / "nope.json"], [], 2, 20_000)


def test_the_analysis_signs_on_records_with_known_returns():
    """Native frames add 1 to every policy, native-trained policies 2 more on either
    frames: the frames' effect is +1, the policies' +2, and own − other frames is
    +1 for a native-trained run and −1 for a gymnasium-trained one."""
    def record(name, trained_on, native, gym):
        return {"dir": name, "trained_on": trained_on,
                "returns": {"ale_vector": [native, native], "gymnasium": [gym, gym]}}
    records = [record("n0", "ale_vector", 4.0, 3.0), record("n1", "ale_vector", 6.0, 5.0),
               record("g0", "gymnasium", 2.0, 1.0), record("g1", "gymnasium", 4.0, 3.0)]
    result = xb.analyse(records)
    for group in ("ale_vector", "gymnasium", "all"):
        assert result["frames_effect"][group]["native_minus_gymnasium_frames"] == 1.0
    for frames in ("ale_vector", "gymnasium"):
        assert result["policy_effect"][frames]["difference"] == 2.0
    assert result["home_advantage"]["own_minus_other_frames"] == 0.0
    assert result["means"] == {"ale_vector": {"ale_vector": 5.0, "gymnasium": 4.0},
                               "gymnasium": {"ale_vector": 3.0, "gymnasium": 2.0}}
    native_only = xb.analyse(records[:2])  # an empty group: its cells are NaN, not errors
    assert math.isnan(native_only["policy_effect"]["ale_vector"]["difference"])
    assert math.isnan(native_only["means"]["gymnasium"]["ale_vector"])


def test_each_policy_is_scored_on_both_backends_with_the_sticky_actions_asked(monkeypatch):
    calls = []

    def evaluate(checkpoint, episodes, policy, seed, max_steps, overrides):
        calls.append((checkpoint, episodes, policy, seed, overrides))
        return {"frames": 7, "returns": [1.0, 2.0], "mean": 1.5, "stderr": 0.5}

    monkeypatch.setattr(xb._script("recipes/evaluate.py"), "evaluate", evaluate)
    records = [{"dir": "r", "checkpoint": "r/x.pt", "trained_on": "gymnasium"}]
    xb.score(records, 2, 5, sticky=0.0)
    assert calls == [("r/x.pt", 2, "sample", 5, ["env.backend=ale_vector",
                                                   "env.repeat_action_probability=0.0"]),
                     ("r/x.pt", 2, "sample", 5, ["env.backend=gymnasium",
                                                   "env.repeat_action_probability=0.0"])]
    assert records[0]["returns"] == {"ale_vector": [1.0, 2.0], "gymnasium": [1.0, 2.0]}
    calls.clear()
    xb.score(records, 2, 5)  # the runs' own sticky actions
    assert [c[-1] for c in calls] == [["env.backend=ale_vector"], ["env.backend=gymnasium"]]


def test_pooled_files_must_have_scored_the_same_sticky_actions(tmp_path):
    old = _earlier(tmp_path / "old.json", ["a"])  # no key: the runs' own sticky actions
    assert len(xb.pooled([old], [], 2, 20_000, None)) == 1
    with pytest.raises(ValueError, match=r"scored with repeat_action_probability None, "
                                         r"this run 0.0"):
        xb.pooled([old], [], 2, 20_000, 0.0)


def test_a_pooled_record_without_returns_on_both_backends_is_refused(tmp_path):
    path = tmp_path / "old.json"
    path.write_text(json.dumps({"episodes": 2, "seed": 0, "records": [
        {"dir": "a", "env": "ALE/Breakout-v5", "trained_on": "gymnasium",
         "returns": {"ale_vector": [1.0, 2.0]}}]}))
    with pytest.raises(ValueError, match=r"holds a record without a dir, env, trained_on "
                                         r"and 2 returns on each backend"):
        xb.pooled([path], [], 2, 0)
    path.write_text(json.dumps({"episodes": 2, "seed": 0, "records": []}))
    with pytest.raises(SystemExit):
        xb.main(["--episodes", "2", "--seed", "0", "--pool-with", str(path),
                 "--out", str(tmp_path / "out")])
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_native_and_gymnasium_runs_are_scored_on_both_frames_and_compared(tmp_path):
    """Two tiny Breakout runs, one per backend: each policy's episodes on its own backend
    are recipes/evaluate.py's, and the table's differences are the per-run means'."""
    tiny = ["env.emulator_threads=1", "env.num_envs=2", "collector.frames_per_batch=64",
            "collector.total_frames=64", "eval.interval_frames=128", "eval.episodes=1",
            "eval.max_steps=30", "optim.critic_epochs=1", "logger.backend=none",
            "checkpoint.interval=1", "update_threads=null", "collector.interleave=1"]
    runs = {}
    for env in ("breakout_native", "breakout"):
        runs[env] = tmp_path / env
        code, err = run_in_process("trpo", runs[env], "--config-name", "config_atari",
                                   f"env={env}", *tiny)
        assert code == 0, err[-2000:]
    result = xb.main([str(runs["breakout_native"]), str(runs["breakout"]), "--episodes", "3",
                      "--out", str(tmp_path / "out")])
    saved = json.loads((tmp_path / "out" / "cross_backend_eval.json").read_text())
    assert saved["commit"] and saved["command"].startswith(
        "bash .ci/venv python benchmarks/cross_backend_eval.py") and "--out" not in saved["command"]
    native, gym = saved["records"]
    assert (native["trained_on"], gym["trained_on"]) == ("ale_vector", "gymnasium")
    evaluate = xb._script("recipes/evaluate.py").evaluate
    for record in (native, gym):  # on its own frames: the plain evaluation's episodes
        own = evaluate(record["checkpoint"], 3, "sample", 20_000, None)["returns"]
        assert record["returns"][record["trained_on"]] == own
        assert all(len(r) == 3 and all(0 <= x <= 864 for x in r)
                   for r in record["returns"].values())
    mean = statistics.fmean
    n, g = native["returns"], gym["returns"]
    assert result["frames_effect"]["ale_vector"]["native_minus_gymnasium_frames"] == (
        pytest.approx(mean(n["ale_vector"]) - mean(n["gymnasium"]), abs=1e-12))
    assert result["frames_effect"]["all"]["native_minus_gymnasium_frames"] == pytest.approx(
        mean([mean(r["ale_vector"]) - mean(r["gymnasium"]) for r in (n, g)]), abs=1e-12)
    assert result["frames_effect"]["all"]["n_pairs"] == 2
    assert result["policy_effect"]["gymnasium"]["difference"] == pytest.approx(
        mean(n["gymnasium"]) - mean(g["gymnasium"]), abs=1e-12)
    assert result["means"]["gymnasium"]["ale_vector"] == pytest.approx(mean(g["ale_vector"]))
    own_minus_other = [mean(n["ale_vector"]) - mean(n["gymnasium"]),
                       mean(g["gymnasium"]) - mean(g["ale_vector"])]
    assert result["home_advantage"]["own_minus_other_frames"] == pytest.approx(
        mean(own_minus_other), abs=1e-12)
    table = (tmp_path / "out" / "cross_backend_eval.md").read_text()
    assert "| native (1) |" in table and "| either (2) |" in table
    seen = []  # evaluate.py hands the sticky-action override to make_env, as a float

    def make_env(env_id, num_envs, **options):
        seen.append(options)
        raise RuntimeError("built")

    module = xb._script("recipes/evaluate.py")
    real = module.make_env
    module.make_env = make_env
    try:
        with pytest.raises(RuntimeError, match="built"):
            module.evaluate(native["checkpoint"], 2, "sample", 0, None,
                            ["env.backend=gymnasium", "env.repeat_action_probability=0"])
    finally:
        module.make_env = real
    assert seen[0]["repeat_action_probability"] == 0.0 and seen[0]["backend"] == "gymnasium"
    # scored one at a time and pooled: the same records and the same analysis
    xb.main([str(runs["breakout_native"]), "--episodes", "3", "--out", str(tmp_path / "a")])
    later = xb.main([str(runs["breakout"]), "--episodes", "3", "--out", str(tmp_path / "b"),
                     "--pool-with", str(tmp_path / "a" / "cross_backend_eval.json")])
    assert later["records"][1].pop("pooled_from") == str(tmp_path / "a" / "cross_backend_eval.json")
    assert sorted(later["records"], key=lambda r: r["dir"]) == sorted(
        result["records"], key=lambda r: r["dir"])
    again = xb.main(["--episodes", "3", "--out", str(tmp_path / "c"),  # no runs: analysed again
                     "--pool-with", str(tmp_path / "out" / "cross_backend_eval.json")])
    for key in ("means", "frames_effect", "policy_effect", "home_advantage"):
        assert json.dumps(later[key], sort_keys=True) == json.dumps(result[key], sort_keys=True)
        assert json.dumps(again[key], sort_keys=True) == json.dumps(result[key], sort_keys=True)
