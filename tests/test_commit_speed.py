"""benchmarks/commit_speed.py: both trees run in alternating order from one worktree that
is removed afterwards, and the ratio is what the runs say."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import commit_speed  # noqa: E402


def test_a_baseline_that_is_no_commit_is_refused_naming_it():
    with pytest.raises(SystemExit, match="--baseline: 'no-such-ref' is not a commit"):
        commit_speed.main(["--baseline", "no-such-ref", "--recipe", "trpo"])


def test_bad_rounds_are_refused_naming_them():
    with pytest.raises(SystemExit, match="--rounds and --frames must be ≥ 1"):
        commit_speed.main(["--baseline", "HEAD", "--recipe", "trpo", "--rounds", "0"])


@pytest.mark.slow
def test_head_against_itself_alternates_and_cleans_up(tmp_path):
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True, check=True).stdout.strip()
    before = subprocess.run(["git", "worktree", "list"], cwd=ROOT, capture_output=True,
                            text=True, check=True).stdout
    result = commit_speed.main(["--baseline", "HEAD", "--recipe", "trpo", "--frames", "1024",
                                "--rounds", "2", "--out", str(tmp_path), "--",
                                "env.num_envs=4", "collector.frames_per_batch=512"])
    assert result["baseline_commit"] == head
    assert [(r["round"], r["tree"]) for r in result["runs"]] == [
        (0, "baseline"), (0, "current"), (1, "current"), (1, "baseline")]
    assert all(r["frames"] == 1024 for r in result["runs"])
    by = {(r["round"], r["tree"]): r["fps"] for r in result["runs"]}
    assert result["paired_ratios"] == pytest.approx(
        [by[(k, "current")] / by[(k, "baseline")] for k in (0, 1)])
    assert json.loads((tmp_path / "commit_speed_trpo.json").read_text()) == result
    assert f"**{result['median_ratio']:.2f}**" in (tmp_path / "commit_speed_trpo.md").read_text()
    after = subprocess.run(["git", "worktree", "list"], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout
    assert after == before  # the baseline's worktree is gone
