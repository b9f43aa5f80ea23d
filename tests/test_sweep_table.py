"""benchmarks/sweep_table.py: the side-by-side table is computed from the sweep files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import sweep_table  # noqa: E402


def _sweep(folder: Path, curves: dict[int, list], command: str, env: str = "Acrobot-v1"):
    folder.mkdir(parents=True)
    (folder / "runs.jsonl").write_text("".join(
        json.dumps({"seed": seed, "env": env, "fps": 1000.0 * (seed + 1), "eval_curve": c})
        + "\n" for seed, c in curves.items()))
    (folder / "meta.json").write_text(json.dumps({"commit": "abc123", "command": command}))
    return folder


def test_a_row_counts_stable_seeds_dips_and_never_as_above_every_frame(tmp_path):
    folder = _sweep(tmp_path / "fwd", {
        0: [[0, -500], [5000, -90], [10000, -120], [15000, -80]],   # stable from 15,000
        1: [[0, -500], [5000, -95], [10000, -85], [15000, -85]],    # stable from 5,000
        2: [[0, -500], [5000, -300], [10000, -200], [15000, -150]],  # never
    }, "bash .ci/venv python benchmarks/seed_sweep.py --recipe mdpo -- loss.kl_direction=forward")
    r = sweep_table.row(folder)
    assert (r["stable"], r["seeds"], r["failing"]) == (2, 3, [2])
    assert r["median_stable"] == 15000  # of 15,000, 5,000 and never
    assert r["median_first"] == 5000
    assert (r["dips"], r["after_first"]) == (1, 4)  # seed 0's -120; seed 2 never got there
    assert r["overrides"] == "loss.kl_direction=forward" and r["median_fps"] == 2000.0
    line = sweep_table.table([r]).splitlines()[2]
    assert "| 2 of 3 | 15,000 | 5,000 | 1 of 4 | 2 | 2,000 |" in line


def test_a_sweep_that_never_gets_there_has_a_median_of_never(tmp_path):
    folder = _sweep(tmp_path / "s", {0: [[0, -500], [5000, -300]]}, "seed_sweep.py", "Acrobot-v1")
    r = sweep_table.row(folder)
    assert r["overrides"] == "none" and "| never | never | 0 of 0 | 0 |" in sweep_table.table([r])


def test_a_folder_without_runs_is_one_usage_line_and_writes_nothing(tmp_path):
    (tmp_path / "empty").mkdir()
    out = tmp_path / "table.md"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "sweep_table.py"),
                           str(tmp_path / "empty"), "--out", str(out)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and not out.exists()
    assert proc.stderr.strip().splitlines()[-1].endswith(
        f"not a seed_sweep.py result folder (no runs.jsonl): {tmp_path / 'empty'}")


def test_two_envs_in_one_sweep_are_refused(tmp_path):
    folder = _sweep(tmp_path / "mixed", {0: [[0, 1.0]]}, "x")
    with (folder / "runs.jsonl").open("a") as f:
        f.write(json.dumps({"seed": 1, "env": "CartPole-v1", "fps": 1.0,
                            "eval_curve": [[0, 1.0]]}) + "\n")
    with pytest.raises(SystemExit, match="one env per sweep"):
        sweep_table.row(folder)


def test_pool_joins_halves_of_one_round_and_shows_the_final_policy_scores(tmp_path):
    command = "bash .ci/venv python benchmarks/seed_sweep.py --recipe trpo -- optim.max_kl=0.02"
    a = _sweep(tmp_path / "d_a", {0: [[0, -900], [5000, -150]]}, command, "Pendulum-v1")
    b = _sweep(tmp_path / "d_b", {1: [[0, -900], [5000, -250]], 2: [[0, -900], [5000, -190]]},
               command, "Pendulum-v1")
    other = _sweep(tmp_path / "e", {3: [[0, -900], [5000, -120]]}, "seed_sweep.py -- x=1",
                   "Pendulum-v1")
    for folder, scores in ((a, [-150.0]), (b, [-171.0, -160.0]), (other, [-140.0])):
        runs = [json.loads(x) for x in (folder / "runs.jsonl").read_text().splitlines()]
        (folder / "runs.jsonl").write_text("".join(
            json.dumps(run | {"final_policy_return": score}) + "\n"
            for run, score in zip(runs, scores, strict=True)))
    groups = sweep_table.pooled([a, other, b])
    assert groups == [[a, b], [other]]
    r = sweep_table.row(groups[0])
    assert (r["folder"], r["seeds"], r["stable"], r["failing"]) == ("d_a + d_b", 3, 2, [1])
    assert r["final_policy"] == (-160.0, -171.0)
    assert sweep_table.table([r]).splitlines()[2].endswith("| -160.0, -171.0 |")
    unscored = _sweep(tmp_path / "u", {4: [[0, -900]]}, "seed_sweep.py -- y=1", "Pendulum-v1")
    assert sweep_table.table([r, sweep_table.row(unscored)]).splitlines()[3].endswith("| – |")
    with pytest.raises(SystemExit, match="--pool: d_a, e have different overrides"):
        sweep_table.row([a, other])
