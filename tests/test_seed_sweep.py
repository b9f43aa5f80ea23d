"""benchmarks/seed_sweep.py: the per-seed table a claim such as "the default run ends
≥ 475 on 5 of 5 seeds" rests on."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import seed_sweep  # noqa: E402


def _summary(curve, env="CartPole-v1"):
    return {"env": env, "algorithm": "a3c (a3c)", "frames": curve[-1][0], "fps": 1000.0,
            "final_eval_return": curve[-1][1], "best_eval_return": max(r for _, r in curve),
            "eval_curve": curve}


def test_records_find_first_and_stable_frames_and_the_table_counts_good_endings():
    good = seed_sweep.seed_record(0, _summary([[0, 20], [10, 480], [20, 300], [30, 500]]))
    bad = seed_sweep.seed_record(1, _summary([[0, 20], [10, 500], [20, 270]]))
    assert (good["first_at_threshold"], good["stable_from"]) == (10, 30)
    assert (bad["first_at_threshold"], bad["stable_from"]) == (10, None)
    text = seed_sweep.table([good, bad])
    assert "| 1 | 270.0 | 500.0 | 10 | never |" in text
    assert "Final evaluation ≥ 475 on 1 of 2 seeds" in text


def test_from_sweep_writes_the_table_with_the_given_commit(tmp_path):
    sweep = tmp_path / "sweep"
    for seed in (5, 6):
        (sweep / str(seed)).mkdir(parents=True)
        (sweep / str(seed) / "summary.json").write_text(
            json.dumps(_summary([[0, 10], [100, 500]])))
    (sweep / "multirun.yaml").write_text(
        "hydra:\n  overrides:\n    task:\n    - seed=5,6\n    - hydra.x=1\n    - eval.episodes=3\n")
    out = tmp_path / "out"
    seed_sweep.main(["--recipe", "a3c", "--seeds", "5-6", "--out", str(out),
                     "--from-sweep", str(sweep), "--commit", "abc123"])
    meta = json.loads((out / "meta.json").read_text())
    assert meta["commit"] == "abc123"
    assert 'recipes/a3c/train.py -m seed=5,6 eval.episodes=3"' in meta["command"]
    assert [json.loads(x)["seed"] for x in (out / "runs.jsonl").read_text().splitlines()] == [5, 6]


def test_bad_seeds_and_a_missing_commit_stop_with_one_line(tmp_path):
    with pytest.raises(SystemExit, match="--seeds: a range FIRST-LAST or a comma list"):
        seed_sweep.parse_seeds("a-b")
    with pytest.raises(SystemExit, match="--from-sweep needs --commit"):
        seed_sweep.main(["--recipe", "a3c", "--out", str(tmp_path / "o"),
                         "--from-sweep", str(tmp_path)])
    assert not (tmp_path / "o").exists()


def test_final_policy_score_reads_the_last_checkpoint_on_fresh_episodes(tmp_path):
    """--final-episodes: the last checkpoint's policy (not an earlier one), on episodes
    seeded by the run's seed, the same score every time it is asked."""
    import shutil

    import torch

    sys.path.insert(0, str(Path(__file__).parent / "recipes"))
    from recipe_cli import run_in_process

    run = tmp_path / "3"
    code, err = run_in_process("trpo", run, "env=pendulum", "seed=3", "env.num_envs=16",
                               "collector.frames_per_batch=512", "collector.total_frames=1024",
                               "eval.interval_frames=1024", "checkpoint.interval=1",
                               "logger.backend=none")
    assert code == 0, err
    assert len(list((run / "checkpoints").glob("*.pt"))) == 2
    mean, sem = seed_sweep.final_policy_return(run, 6, 3)
    assert (mean, sem) == seed_sweep.final_policy_return(run, 6, 3)
    assert -200 * 16.3 <= mean <= 0 and sem > 0  # Pendulum's reward is in [-16.3, 0]
    assert seed_sweep.final_policy_return(run, 6, 4)[0] != mean  # other episodes
    earlier = tmp_path / "earlier"
    shutil.copytree(run, earlier)
    sorted((earlier / "checkpoints").glob("*.pt"))[-1].unlink()
    assert seed_sweep.final_policy_return(earlier, 6, 3)[0] != mean  # the last one counts

    empty = tmp_path / "empty"
    (empty / "checkpoints").mkdir(parents=True)
    with pytest.raises(SystemExit, match="--final-episodes: no checkpoint in"):
        seed_sweep.final_policy_return(empty, 6, 3)
    torch.save({"frames": 10}, empty / "checkpoints" / "frames_0000000010.pt")
    with pytest.raises(SystemExit, match="has no actor and config"):
        seed_sweep.final_policy_return(empty, 6, 3)


def test_the_table_shows_the_final_policy_column_when_scored():
    record = seed_sweep.seed_record(0, _summary([[0, 20], [10, 500]]))
    record |= {"final_policy_return": 480.25, "final_policy_sem": 3.5,
               "final_policy_episodes": 100}
    text = seed_sweep.table([record])
    assert text.splitlines()[2].endswith("| 480.2 ± 3.5 |")
    assert "Final policy over 100 episodes: median 480.2, worst 480.2." in text


def test_protocol_overrides_are_the_suites_and_the_users_keys_win():
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import run

    got = seed_sweep.protocol_overrides("trpo", ["eval.interval_frames=2000", "seed=3"])
    assert got[0] == f"collector.total_frames={run.FRAMES}"
    assert "eval.episodes=10" in got and "threads=1" in got
    assert [o for o in got if o.startswith("eval.interval_frames")] == [
        "eval.interval_frames=2000"]  # the user's value, once
    assert not any(o.startswith("logger.backend") for o in got)  # seed_sweep sets it
    assert "eval.interval_frames=5000" in seed_sweep.protocol_overrides("reps", [])
    with pytest.raises(SystemExit, match="--protocol: the suite runs no 'nosuch' recipe"):
        seed_sweep.protocol_overrides("nosuch", [])
