"""The benchmark suite: a --quick run of this project's side, and the report's arithmetic.

Timings are never asserted; only that the files are written and say what the runs did.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str, path: str):
    """Import a benchmarks/ script under a unique name (``run``, ``common`` are generic)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


suite = _load("benchmark_suite_run", "run.py")
report = _load("benchmark_suite_report", "report.py")
collection_ceiling = _load("benchmark_collection_ceiling", "collection_ceiling.py")
frame_resize_cost = _load("benchmark_frame_resize_cost", "frame_resize_cost.py")
ProtocolClock = _load("benchmark_peers_common", "peers/common.py").ProtocolClock


@pytest.mark.slow
def test_quick_run_of_our_side_writes_jsonl_markdown_png_and_docs(tmp_path):
    out, docs = tmp_path / "out", tmp_path / "benchmarks.md"
    docs.write_text(f"# Title\n\nkept above\n\n{report.BEGIN}\nstale numbers 12345\n"
                    f"{report.END}\n\nkept below\n")
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--quick", "--frames", "4096",
         "--envs", "CartPole-v1", "--libraries", "trpo", "--out", str(out), "--docs", str(docs)],
        cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]

    runs = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(runs) == 1
    r = runs[0]
    assert (r["library"], r["env"], r["seed"], r["status"]) == ("trpo", "CartPole-v1", 0, "ok")
    assert r["ours"] and r["budget"] == 4096 and r["frames"] >= 4096
    assert r["eval_curve"][0][0] == 0 and r["eval_curve"][-1][0] == r["frames"]
    assert r["final_eval_return"] == r["eval_curve"][-1][1]
    assert r["fps"] > 0 and r["wall_s"] > 0

    evals = [json.loads(line) for line in (out / "evals.jsonl").read_text().splitlines()]
    assert [[e["frames"], e["eval_return"]] for e in evals] == r["eval_curve"]
    assert {(e["library"], e["env"], e["seed"]) for e in evals} == {("trpo", "CartPole-v1", 0)}

    md = (out / "suite.md").read_text()
    assert "### CartPole-v1 (threshold 475, budget 4,096 frames)" in md
    row = next(line for line in md.splitlines() if line.startswith("| torchrl_mirror TRPO |"))
    assert f"{r['final_eval_return']:,.1f} [" in row
    if r["eval_curve"][-1][1] < 475:  # 4,096 frames rarely suffice: censored at the budget
        assert "≥4,096" in row and "(0/1 reach)" in row

    png = out / "curves_CartPole-v1.png"
    # suite.md links from its own folder, the docs from theirs, both to the same file
    assert "![curves_CartPole-v1](curves_CartPole-v1.png)" in md
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000

    text = docs.read_text()
    assert text.startswith("# Title\n\nkept above\n\n") and text.endswith("kept below\n")
    assert "stale numbers 12345" not in text and text.count(report.BEGIN) == 1
    assert "| torchrl_mirror TRPO |" in text and "![curves_CartPole-v1](out/curves_" in text
    assert str(tmp_path) not in text  # no path of this machine in the docs
    meta = json.loads((out / "meta.json").read_text())
    assert meta["frames"] == 4096 and meta["seeds"] == [0] and meta["libraries"] == ["trpo"]
    assert meta["machine"]["cores"] >= 1 and meta["versions"]["torchrl"] != "not installed"
    assert meta["launcher"] == "basic" and "on the basic launcher (one run at a time)" in text


def test_the_report_says_when_parallel_runs_make_frames_per_second_incomparable():
    assert "one run at a time" in report._schedule({"launcher": "basic"})
    parallel = report._schedule({"launcher": "joblib"})
    assert "joblib launcher" in parallel and "**not comparable**" in parallel


def _run(label, ours, seed, curve, fps=1000.0, budget=20_000, env="CartPole-v1"):
    return {"label": label, "ours": ours, "env": env, "seed": seed, "budget": budget,
            "status": "ok", "eval_curve": curve, "wall_s": curve[-1][0] / fps, "fps": fps}


def test_aggregate_counts_runs_that_never_get_there_as_the_budget():
    runs = [_run("a", True, 0, [[0, 10], [5000, 480], [10000, 500]]),
            _run("a", True, 1, [[0, 10], [5000, 480], [10000, 400]]),
            _run("a", True, 2, [[0, 10], [5000, 10], [10000, 10]])]
    st = report.aggregate(runs)
    assert st["first"]["reached"] == 2 and st["stable"]["reached"] == 1
    assert st["first"]["median"] == 5000  # 5000, 5000, budget
    assert st["stable"]["median"] == 20_000  # 5000, budget, budget
    assert st["final"]["median"] == 400 and st["best"]["median"] == 480


def test_ratio_table_divides_ours_by_each_peer():
    runs = [_run("ours", True, s, [[0, 0], [5000, 500], [10000, 500]], fps=3000) for s in range(3)]
    runs += [_run("peer", False, s, [[0, 0], [10000, 500], [20000, 500]], fps=1000)
             for s in range(3)]
    md = report.tables(runs)
    assert "| ours | peer | 0.50 | 0.50 | 0.17 | 3.00 |" in md  # wall: (1e4/3e3)/(2e4/1e3)


def test_curves_median_uses_the_latest_evaluation():
    assert report._value_at([[0, 1.0], [5000, 2.0], [10000, 3.0]], 7000) == 2.0
    assert report._value_at([[0, 1.0], [5000, 2.0]], 0) == 1.0


def test_update_docs_replaces_between_markers_or_appends(tmp_path):
    docs = tmp_path / "d.md"
    docs.write_text("intro\n")
    report.update_docs(docs, "first\n")
    report.update_docs(docs, "second\n")
    text = docs.read_text()
    assert text.startswith("intro\n") and "second" in text and "first" not in text
    assert text.count(report.BEGIN) == text.count(report.END) == 1


def test_named_sections_of_one_page_are_replaced_each_on_its_own(tmp_path):
    docs = tmp_path / "d.md"
    docs.write_text("intro\n")
    report.update_docs(docs, "unnamed one\n")
    report.update_docs(docs, "named one\n", block="seeds-15-24")
    report.update_docs(docs, "unnamed two\n")
    report.update_docs(docs, "named two\n", block="seeds-15-24")
    text = docs.read_text()
    begin, end = report.markers("seeds-15-24")
    assert "unnamed two" in text and "named two" in text and "one\n" not in text
    assert text.count(report.BEGIN) == text.count(report.END) == 1
    assert text.count(begin) == text.count(end) == 1
    assert text.index(report.END) < text.index(begin)  # each stays where it was put
    with pytest.raises(ValueError, match="--block must be letters"):
        report.update_docs(docs, "x\n", block="a b")
    assert docs.read_text() == text


def test_missing_recipe_is_skipped_with_a_message(tmp_path, monkeypatch):
    monkeypatch.setitem(suite.OURS, "future", suite.Recipe("torchrl_mirror FUTURE",
                                                           "recipes/future/train.py",
                                                           suite.CLASSIC))
    args = suite.parse_args(["--libraries", "trpo,future", "--quick", "--out", str(tmp_path)])
    ok, skipped = suite.available(args)
    assert ok == ["trpo"]
    assert skipped == ["torchrl_mirror FUTURE: recipes/future/train.py does not exist yet"]
    assert set(suite.OURS) >= {"trpo", "reps", "a3c"}


def test_peer_interpreters_and_the_public_command():
    args = suite.parse_args(["--peer-python", "/x/py", "--peer-python", "tianshou-trpo=/y/py"])
    assert suite.peer_python(args, "sb3-trpo") == "/x/py"
    assert suite.peer_python(args, "tianshou-trpo") == "/y/py"
    assert suite.peer_python(args, "torchrl-ppo") == sys.executable  # ours, not the peers'
    assert args.seeds == [0, 1, 2, 3, 4] and args.frames == suite.FRAMES
    assert suite.parse_args(["--seeds", "3", "--first-seed", "5"]).seeds == [5, 6, 7]
    with pytest.raises(SystemExit):
        suite.parse_args(["--peer-python", "nope=/y/py"])
    with pytest.raises(SystemExit):
        suite.parse_args(["--libraries", "trpo,nope"])
    cmd = suite.public_command(["--quick", "--peer-python", "/x/py", "--peer-python",
                                "tianshou-trpo=/y/py", "--out", "/tmp/o"])
    assert "/x/py" not in cmd and "/y/py" not in cmd and "/tmp/o" not in cmd
    assert "--peer-python '<peer python>'" in cmd and "tianshou-trpo=<peer python>" in cmd


def test_peer_clock_evaluates_on_the_protocols_schedule():
    calls = []
    clock = ProtocolClock(lambda obs: 0, "CartPole-v1", 0, interval=5000, episodes=1)
    clock.act = lambda obs: calls.append(1) or 0  # always push left: a short episode
    for frames in (0, 2048, 4096, 6144, 8192, 10240):
        clock.maybe_evaluate(frames)
    clock.finish(12288)
    assert [f for f, _ in clock.curve] == [0, 6144, 10240, 12288]
    assert all(8 <= r <= 12 for _, r in clock.curve)  # CartPole falls in ~10 steps
    assert clock.eval_seconds > 0 and calls


@pytest.mark.slow
def test_collection_ceiling_reports_ratios(tmp_path):
    rows = collection_ceiling.main(["--envs", "CartPole-v1", "--raw-steps", "800",
                                    "--batches", "3", "--repeats", "1", "--out", str(tmp_path)])
    assert [(r["config"], r["num_envs"]) for r in rows] == [
        ("recipes/trpo/config_sample_efficient.yaml", 8), ("recipes/trpo/config_fast.yaml", 128)]
    for row in rows:
        assert row["target"] == 0.30 and row["rounds"] == 3
        samples = row["samples"]
        paired = [p / r for p, r in zip(samples["pipeline"], samples["raw"], strict=True)]
        assert row["paired_ratios"] == pytest.approx(paired) and len(paired) == 3
        assert row["ratio"] == pytest.approx(sorted(paired)[1])  # the median of the pairs
        assert row["ratio_of_medians"] == pytest.approx(row["pipeline_frames_per_s"]
                                                        / row["raw_steps_per_s"])
        assert row["met"] == (row["ratio"] >= 0.30)
    saved = json.loads((tmp_path / "collection_ceiling.json").read_text())
    assert [r["env"] for r in saved] == ["CartPole-v1", "CartPole-v1"]
    md = (tmp_path / "collection_ceiling.md").read_text()
    assert "| CartPole-v1 (`recipes/trpo/config_sample_efficient.yaml`) | 8 × 1,024 |" in md
    assert "| CartPole-v1 (`recipes/trpo/config_fast.yaml`) | 128 × 4,096 |" in md
    assert all(r["commit"] == collection_ceiling.git_commit(tmp_path) for r in saved)
    assert f"commit {saved[0]['commit'][:12]}, " in md


@pytest.mark.slow
def test_collection_ceiling_measures_interleaved_groups_against_both_baselines(tmp_path):
    """collector.interleave=2 on Breakout: the baseline steps with one group's emulator
    threads, the second one with both groups' threads in one env."""
    (row,) = collection_ceiling.main(["--envs", "ALE/Breakout-v5", "--only",
                                      "collector.interleave=2", "--quick", "--out",
                                      str(tmp_path)])
    assert row["config"].endswith("env.backend=ale_vector collector.interleave=2")
    threads = row["emulator_threads"]  # one group's: one per core but one, ≤ 4 copies
    assert threads in (1, 2, 3, 4) and row["second_baseline"] == f"{2 * threads} emulator threads"
    assert row["ratio_vs_default_obs"] == pytest.approx(
        row["samples"]["pipeline"][0] / row["samples"]["raw_default_obs"][0])
    md = (tmp_path / "collection_ceiling.md").read_text()
    assert f"({2 * threads} emulator threads: " in md


def test_collection_ceiling_only_names_a_case_that_does_not_exist(capsys):
    with pytest.raises(SystemExit):
        collection_ceiling.main(["--envs", "CartPole-v1", "--only", "env.backend=ale_vector"])
    err = capsys.readouterr().err
    assert "--only: no case of ['CartPole-v1'] has the override 'env.backend=ale_vector'" in err


def test_frame_resize_cost_times_both_chains_and_checks_they_agree(tmp_path):
    result = frame_resize_cost.main(["--frames", "2", "--repeats", "2", "--rounds", "1",
                                     "--out", str(tmp_path)])
    names = ["TorchRL ToTensorImage → Resize → FlattenObservation", "LinearResize"]
    assert list(result["ms"]) == names and all(result["ms"][n] > 0 for n in names)
    assert result["speedup"] == pytest.approx(result["ms"][names[0]] / result["ms"][names[1]])
    assert result["max_gap_grey_levels"] < 1e-3  # the same frames
    assert result["command"].endswith("frame_resize_cost.py --frames 2 --repeats 2 --rounds 1")
    assert json.loads((tmp_path / "frame_resize_cost.json").read_text()) == result
    assert f"| LinearResize | {result['ms']['LinearResize']:.3f} |" in (
        tmp_path / "frame_resize_cost.md").read_text()


def test_collection_ceiling_says_within_noise_when_the_interval_crosses_the_target():
    wide = [0.5, 0.6, 0.65, 0.72, 0.75, 0.8, 0.9, 0.74]
    tight = [0.74, 0.75, 0.76, 0.75, 0.74, 0.76]
    lo, hi = collection_ceiling.median_interval(wide)
    assert lo < 0.70 < hi
    row = {"target": 0.70, "paired_ratios": wide, "ratio": 0.73}
    assert collection_ceiling.verdict(row) == "yes, within noise"
    assert collection_ceiling.verdict(dict(row, paired_ratios=tight, ratio=0.75)) == "yes"
    assert collection_ceiling.verdict(dict(row, ratio=0.68)) == "**no**, within noise"
    low = [x - 0.3 for x in tight]
    assert collection_ceiling.verdict(dict(row, paired_ratios=low, ratio=0.45)) == "**no**"
    assert collection_ceiling.interval([0.5]) == "—"  # one round: no interval
    assert collection_ceiling.rounds({"repeats": 3, "rounds": 12}) == "3 × 4 rounds"


def test_collection_ceiling_keeps_the_rows_it_did_not_measure(tmp_path):
    breakout = {"env": "ALE/Breakout-v5", "config": "recipes/trpo/config_atari.yaml",
                "num_envs": 8, "frames_per_batch": 4096, "raw_steps_per_s": 100.0,
                "pipeline_frames_per_s": 50.0, "pipeline_random_policy_frames_per_s": 60.0,
                "ratio": 0.5, "ratio_random_policy": 0.6, "target": 0.7, "met": False,
                "date": "2026-01-01", "command": "earlier", "repeats": 3}
    stale = dict(breakout, env="CartPole-v1", config="recipes/trpo/config_sample_efficient.yaml",
                 ratio=9.0)
    undated = {k: v for k, v in breakout.items() if k not in ("date", "command")}
    undated["config"] = "recipes/trpo/config_atari.yaml env.grayscale=transform"
    (tmp_path / "collection_ceiling.json").write_text(json.dumps([breakout, stale, undated]))
    rows = collection_ceiling.main(["--envs", "CartPole-v1", "--raw-steps", "800",
                                    "--batches", "1", "--repeats", "1", "--out", str(tmp_path)])
    # CASES order; the CartPole row measured now replaces the stale one, Breakout's stays
    assert [r["config"] for r in rows] == ["recipes/trpo/config_sample_efficient.yaml",
                                          "recipes/trpo/config_fast.yaml",
                                          "recipes/trpo/config_atari.yaml"]
    assert rows[0]["ratio"] != 9.0 and rows[0]["repeats"] == 1
    assert rows[2] == breakout  # and the undated row is dropped: no provenance
    md = (tmp_path / "collection_ceiling.md").read_text()
    assert "| 2026-01-01, ×3, `earlier` |" in md


FAKE_RECIPE = '''
import json, sys
from pathlib import Path
assert "--multirun" in sys.argv and "hydra/launcher=basic" in sys.argv
args = dict(a.split("=", 1) for a in sys.argv[1:] if "=" in a)
if Path(sys.argv[0]).parent.name == "fail":
    sys.exit("error: model.hidden: broken on purpose")
frames = int(args["collector.total_frames"])
for seed in args["seed"].split(","):
    run = Path(args["hydra.sweep.dir"]) / args["hydra.sweep.subdir"].replace("${seed}", seed)
    run.mkdir(parents=True)
    curve = [[0, 10.0], [frames // 2, 480.0], [frames, 500.0]]
    (run / "summary.json").write_text(json.dumps({
        "algorithm": "fake", "env": "CartPole-v1", "frames": frames, "wall_s": frames / 2000,
        "fps": 2000.0, "final_eval_return": 500.0, "best_eval_return": 500.0,
        "eval_curve": curve}))
'''

FAKE_PEER = '''
import argparse, json
p = argparse.ArgumentParser()
for k in ("--env", "--seed", "--frames", "--interval", "--episodes", "--out"):
    p.add_argument(k)
a = p.parse_args()
f = int(a.frames)
json.dump({"library": "fake peer", "algorithm": "fake", "env": a.env, "seed": int(a.seed),
           "frames": f, "wall_s": f / 1000, "fps": 1000.0, "final_eval_return": 500.0,
           "best_eval_return": 500.0, "eval_curve": [[0, 10.0], [f, 500.0]],
           "versions": {"fakelib": "1.0"}}, open(a.out, "w"))
'''


def test_suite_records_failures_and_divides_ours_by_the_peer(tmp_path, monkeypatch):
    for name, text in (("good/train.py", FAKE_RECIPE), ("fail/train.py", FAKE_RECIPE),
                       ("peer.py", FAKE_PEER)):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text(text)
    for folder in ("good", "fail"):
        (tmp_path / folder / "config.yaml").write_text("seed: 0\n")
    monkeypatch.setitem(suite.OURS, "good", suite.Recipe("ours good", str(tmp_path / "good"
                                                                          / "train.py"),
                                                         suite.CLASSIC))
    monkeypatch.setitem(suite.OURS, "fail", suite.Recipe("ours fail", str(tmp_path / "fail"
                                                                          / "train.py"),
                                                         suite.CLASSIC))
    monkeypatch.setitem(suite.PEERS, "fake", suite.Peer("fake peer", str(tmp_path / "peer.py"),
                                                        "json"))
    out = tmp_path / "out"
    meta = suite.main(["--envs", "CartPole-v1,Acrobot-v1", "--libraries", "good,fail,fake",
                       "--seeds", "2",
                       "--frames", "10000", "--out", str(out), "--no-docs"])
    runs = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    # per env and seed every library, the order rotated per seed and per env
    assert [(r["env"], r["library"], r["seed"]) for r in runs] == [
        ("CartPole-v1", "good", 0), ("CartPole-v1", "fail", 0), ("CartPole-v1", "fake", 0),
        ("CartPole-v1", "fail", 1), ("CartPole-v1", "fake", 1), ("CartPole-v1", "good", 1),
        ("Acrobot-v1", "fail", 0), ("Acrobot-v1", "fake", 0), ("Acrobot-v1", "good", 0),
        ("Acrobot-v1", "fake", 1), ("Acrobot-v1", "good", 1), ("Acrobot-v1", "fail", 1)]
    assert meta["order"] == "seed" and "before any library runs the next" in md_of(out)
    assert {r["status"] for r in runs if r["library"] == "fail"} == {"failed (exit 1)"}
    assert meta["peer_versions"] == {"fake peer": {"fakelib": "1.0"}}
    md = (out / "suite.md").read_text()
    assert "ours fail on CartPole-v1, seed 0: failed (exit 1): error: model.hidden: broken" in md
    # ours: first 5,000, stable 5,000, wall 5 s, 2,000 frames/s; peer: 10,000, 10,000, 10 s, 1,000
    assert "| ours good | fake peer | 0.50 | 0.50 | 0.50 | 2.00 |" in md
    assert "| ours fail |" not in md


def md_of(out):
    return (out / "suite.md").read_text()


def test_library_order_runs_all_seeds_of_a_library_and_parallel_launchers_need_it(capsys):
    assert suite.schedule(["a", "b", "c"], [0, 1], 1, "library") == [
        ("b", [0, 1]), ("c", [0, 1]), ("a", [0, 1])]
    assert suite.schedule(["a", "b", "c"], [0, 1, 2], 0, "seed") == [
        ("a", [0]), ("b", [0]), ("c", [0]), ("b", [1]), ("c", [1]), ("a", [1]),
        ("c", [2]), ("a", [2]), ("b", [2])]
    assert suite.parse_args(["--launcher", "joblib"]).order == "library"
    assert suite.parse_args([]).order == "seed"
    with pytest.raises(SystemExit):
        suite.parse_args(["--launcher", "joblib", "--order", "seed"])
    assert "--order seed runs one seed at a time; --launcher joblib" in capsys.readouterr().err


def test_suites_run_side_by_side_merge_into_one_with_both_commands(tmp_path):
    sources = []
    for name, env in (("a", "CartPole-v1"), ("b", "Pendulum-v1")):
        folder = tmp_path / name
        folder.mkdir()
        (folder / "runs.jsonl").write_text(json.dumps({"env": env, "seed": 5}) + "\n")
        (folder / "evals.jsonl").write_text(json.dumps({"env": env}))  # no final newline
        (folder / "meta.json").write_text(json.dumps({
            "command": f"run.py --envs {env}", "commit": "abc", "envs": [env],
            "peer_versions": {f"peer {name}": {}}, "launcher": "basic"}))
        sources.append(folder)
    meta = report.merge_suites(sources, tmp_path / "merged")
    runs = report.load_runs(tmp_path / "merged")
    assert [run["env"] for run in runs] == ["CartPole-v1", "Pendulum-v1"]
    evals = (tmp_path / "merged" / "evals.jsonl").read_text().splitlines()
    assert [json.loads(line)["env"] for line in evals] == ["CartPole-v1", "Pendulum-v1"]
    assert meta["command"] == "run.py --envs CartPole-v1 & run.py --envs Pendulum-v1"
    assert meta["commit"] == "abc" and meta["envs"] == ["CartPole-v1", "Pendulum-v1"]
    assert set(meta["peer_versions"]) == {"peer a", "peer b"}
    assert "2 suites of the command ran side by side" in report._schedule(meta)
    assert "side by side" not in report._schedule({"launcher": "basic"})


def test_random_play_counts_whole_episodes_across_rollout_chunks():
    """Chunks of 7 steps cut most CartPole episodes; each finished one is still counted
    once and whole (a return split at a chunk boundary would fall below 8)."""
    random_play = _load("benchmark_random_play", "random_play.py")
    returns = random_play.random_returns("CartPole-v1", 60, seed=0, copies=4, chunk=7)
    assert len(returns) == 60
    assert min(returns) >= 8  # CartPole's shortest random episodes last about 8 steps
    assert 12 < sum(returns) / len(returns) < 35  # random play averages about 22


def test_random_play_runs_on_the_native_backend_and_refuses_it_off_ale(tmp_path):
    """--backend ale_vector plays Breakout on ale-py's C++ vector env; a non-ALE id is
    refused with make_env's one line, before any file is written."""
    random_play = _load("benchmark_random_play", "random_play.py")
    returns = random_play.random_returns("ALE/Breakout-v5", 4, seed=0, copies=4,
                                         backend="ale_vector")
    assert len(returns) == 4 and all(r >= 0 and r == int(r) for r in returns)
    out = tmp_path / "random.json"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "random_play.py"), "--env",
                           "CartPole-v1", "--backend", "ale_vector", "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and not out.exists()
    assert proc.stderr.strip() == (
        "error: env.backend=ale_vector serves ALE ids (ALE/...), got 'CartPole-v1'")


def test_the_commit_stamp_is_dirty_when_code_git_does_not_track_would_run(tmp_path,
                                                                        monkeypatch):
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(tmp_path)]
    (tmp_path / "torchrl_mirror").mkdir()
    (tmp_path / "torchrl_mirror" / "core.py").write_text("x = 1\n")
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "c"], check=True)
    monkeypatch.setattr(suite, "ROOT", tmp_path)
    clean = suite.git_commit()
    assert clean and not clean.endswith("-dirty") and clean != "unknown"
    # results and notes git does not track leave the stamp clean
    (tmp_path / "benchmarks" / "results" / "sweep").mkdir(parents=True)
    (tmp_path / "benchmarks" / "results" / "sweep" / "meta.yaml").write_text("a: 1\n")
    (tmp_path / "torchrl_mirror" / "notes.txt").write_text("later\n")
    assert suite.git_commit() == clean
    # a module not yet added would run under a commit that lacks it
    (tmp_path / "torchrl_mirror" / "new_collector.py").write_text("y = 2\n")
    assert suite.git_commit() == clean + "-dirty"
    subprocess.run([*git, "add", "torchrl_mirror/new_collector.py"], check=True)
    assert suite.git_commit() == clean + "-dirty"  # staged, still not in HEAD
    subprocess.run([*git, "commit", "-q", "-m", "d"], check=True)
    assert not suite.git_commit().endswith("-dirty")


step_size_trace = _load("benchmark_step_size_trace", "step_size_trace.py")


def test_step_size_trace_table_takes_medians_over_seeds_of_each_third():
    def run(lib, seed, kls, **extra):
        trace = [{"frames": 2048 * (i + 1), "kl": kl, "entropy": 0.5, **extra}
                 for i, kl in enumerate(kls)]
        return {"library": lib, "seed": seed, "env": "CartPole-v1", "trace": trace,
                "eval_curve": [[0, 10.0], [4096, 480.0], [6144, 500.0]], "fps": 1.0}
    records = [run("mdpo-reverse", 0, [3, 3, 2, 2, 1, 1], penalty=6.0),
               run("mdpo-reverse", 1, [5, 5, 4, 4, 3, 3], penalty=6.0),
               run("mdpo-reverse", 2, [9, 9, 8, 8, 7, 7], penalty=6.0),
               run("torchrl-ppo", 0, [1, 1, 1, 1, 1, 1], clip_fraction=0.25)]
    rows = step_size_trace.table(records).splitlines()
    mdpo = next(r for r in rows if r.startswith("| mdpo-reverse"))
    assert "5.00e+00 / 4.00e+00 / 3.00e+00 | 3.00e+00 | — | 6.0 |" in mdpo
    assert "| 0.500 / 0.500 / 0.500 | 4,096 / 4,096 / 4,096 | 500.0 |" in mdpo
    ppo = next(r for r in rows if r.startswith("| torchrl-ppo"))
    assert "| 0.250 | — |" in ppo


@pytest.mark.slow
def test_step_size_trace_runs_mdpo_and_the_ppo_peer_and_records_both_traces(tmp_path):
    out = tmp_path / "trace"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "step_size_trace.py"), "--env",
         "CartPole-v1", "--seeds", "0", "--frames", "6144", "--override", "optim.epochs=2",
         "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    records = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert [r["library"] for r in records] == ["mdpo-reverse", "torchrl-ppo"]
    assert all(r["overrides"] == ["optim.epochs=2"] for r in records)  # both got it
    mdpo, ppo = records
    # six iterations of 1,024 frames; MDPO's penalty 1/t_k = K / (K - k + 1) over K = 6
    frames = [[t["frames"] for t in r["trace"]] for r in records]
    assert frames == [[1024 * k for k in range(1, 7)]] * 2
    assert [t["penalty"] for t in mdpo["trace"]] == pytest.approx([6 / (7 - k) for k in
                                                                   range(1, 7)], abs=1e-12)
    assert all(t["kl"] > 0 for t in mdpo["trace"])  # an exact KL after a real update
    assert all(0 <= t["clip_fraction"] <= 1 and t["kl"] == t["kl"] for t in ppo["trace"])
    # two actions: the entropy of a policy that is not deterministic lies in (0, log 2]
    assert all(0 < t["entropy"] <= math.log(2) + 1e-6 for r in records for t in r["trace"])
    meta = json.loads((out / "meta.json").read_text())
    assert meta["command"].endswith("--seeds 0 --frames 6144 --override optim.epochs=2")
    assert "| mdpo-reverse | 1 |" in (out / "table.md").read_text()
    assert "with optim.epochs=2" in (out / "table.md").read_text()


@pytest.mark.slow  # 9-20 s: keeps the fast tier under 5 minutes on slower machines
def test_step_size_trace_names_a_bad_override_and_writes_nothing(tmp_path):
    out = tmp_path / "trace"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "step_size_trace.py"), "--env",
         "CartPole-v1", "--seeds", "0", "--frames", "2048", "--override", "optim.lrr=1",
         "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines()[-1].startswith(
        "MDPO (reverse, seed 0) failed (status 2): error: optim.lrr: not a setting of this "
        "recipe; did you mean optim.lr?")
    assert not out.exists()


@pytest.mark.slow  # 9-20 s: keeps the fast tier under 5 minutes on slower machines
def test_the_torchrl_ppo_peer_follows_the_configs_lr_schedule(tmp_path):
    """The peer takes optim.lr_schedule from recipes/mdpo's config, as the recipe does:
    with ``linear`` over 4,096 frames, its k-th 1,024-frame iteration steps at
    lr₀ · (1 − (k − 1) / 4)."""
    out = tmp_path / "run.json"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "peers" / "torchrl_ppo.py"), "--env",
         "CartPole-v1", "--frames", "4096", "--interval", "4096", "--episodes", "2",
         "--override", "optim.lr_schedule=linear", "--override", "optim.epochs=1",
         "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(out.read_text())
    assert [row["lr"] for row in result["behaviour"]] == pytest.approx(
        [3e-3, 2.25e-3, 1.5e-3, 0.75e-3], abs=1e-12)
    assert result["settings"]["lr_schedule"] == "linear"
