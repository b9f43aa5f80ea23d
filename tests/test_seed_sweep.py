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
