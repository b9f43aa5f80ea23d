"""Breakout TRPO training speed on the two Atari backends, in one invocation.

    bash .ci/venv python benchmarks/atari_backends.py                 # 3 rounds × 3 batches
    bash .ci/venv python benchmarks/atari_backends.py --rounds 1 --batches 2   # a smoke run
    bash .ci/venv python benchmarks/atari_backends.py --side-by-side 2  # two runs at once

Runs ``recipes/trpo/train.py --config-name config_atari`` (the report's setup: 8 copies,
4,096-frame batches, the 64-unit policy) on ``env=breakout`` with ``env.backend=gymnasium``
(the baseline), with ``env.backend=ale_vector`` and with ``env.backend=ale_vector
collector.interleave=2`` (two groups of copies stepped in turn,
``torchrl_mirror.training.InterleavedCollector``), the gymnasium backend with
``update_threads=0``, and ``env=breakout_native`` (config_atari's default: interleaved, the
update on every core), alternating, ``--rounds`` times each, every run
``--batches`` TRPO iterations long, one torch thread (``threads=1``; ``ale_vector``'s
emulator threads follow ``env.emulator_threads``, default 0: one per core but one, per
group). The runs of a round are seconds apart, so a ratio ÷ gymnasium within one round
cancels most of a shared machine's drift; the reported ratios are medians over rounds.
frames/s is the recipe's own (summary.json: training time, evaluation excluded);
evaluation is limited to the first and last (2 episodes, 200 steps) so the runs time the
training loop.

``--side-by-side N`` times the way the long runs go on a small machine (kl_direction.py's
jobs, two at a time on 2 cores): each case's N runs start together, seeds ``round·N + k``,
each with its update on its one thread (``update_threads=null``, so the ``_update_all_cores``
cases are left out), and a case's frames/s is the sum of its runs', the machine's
throughput. ``--cases`` picks the backends (gymnasium, the baseline, always runs).

Writes atari_backends.json (with the commit and command) into --out (default
benchmarks/results). Reported, never asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from concurrent.futures import ThreadPoolExecutor
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from protocol import paired_rounds, recipe_summary, recorded_command  # noqa: E402
from run import git_commit  # noqa: E402

BACKENDS = {  # name → the recipe overrides that select it (env=breakout: the gymnasium
    # backend's group, pinned, since config_atari is env=breakout_native)
    "gymnasium": ["env=breakout", "env.backend=gymnasium"],
    "ale_vector": ["env=breakout", "env.backend=ale_vector"],
    "ale_vector_interleave2": ["env=breakout", "env.backend=ale_vector",
                               "collector.interleave=2"],
    # the update (GAE, TRPO step, critic fit) on every core, the collection on one thread
    "gymnasium_update_all_cores": ["env=breakout", "env.backend=gymnasium",
                                   "update_threads=0"],
    "ale_vector_interleave2_update_all_cores": ["env=breakout_native"],  # config_atari's
}


ONE_UPDATE_THREAD = "update_threads=null"  # what kl_direction.py gives jobs side by side


def train_fps(backend: str, batches: int, seed: int, extra: list[str]) -> dict:
    """One recipe run: its summary's frames/s and wall time."""
    frames = 4096 * batches
    summary = recipe_summary(
        ROOT / "recipes" / "trpo" / "train.py",
        ["--config-name", "config_atari", *BACKENDS[backend], f"seed={seed}",
         "threads=1", f"collector.total_frames={frames}", f"eval.interval_frames={frames}",
         "eval.episodes=2", "eval.max_steps=200", "logger.backend=none",
         "checkpoint.interval=0", *extra], cwd=ROOT, label=backend)
    return {"backend": backend, "seed": seed, "frames": summary["frames"],
            "fps": summary["fps"], "wall_s": summary["wall_s"]}


def side_by_side_fps(backend: str, batches: int, round_: int, runs: int,
                     extra: list[str]) -> dict:
    """``runs`` recipe runs of one backend at once (seeds ``round_·runs + k``), each with
    its update on the collection's one thread, as kl_direction.py runs its jobs; ``fps``
    is their sum, the machine's training throughput."""
    with ThreadPoolExecutor(runs) as pool:
        each = list(pool.map(
            lambda k: train_fps(backend, batches, round_ * runs + k,
                                [ONE_UPDATE_THREAD, *extra]), range(runs)))
    return {"backend": backend, "round": round_, "fps": sum(r["fps"] for r in each),
            "side_by_side": each}


def main(argv=None) -> dict:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="atari_backends.py",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--batches", type=int, default=3, help="TRPO iterations per run")
    parser.add_argument("--cases", nargs="+", choices=list(BACKENDS), default=None,
                        help="the backends to time (gymnasium, the baseline, is always "
                             "one); default: all, or with --side-by-side those without "
                             "update_threads=0")
    parser.add_argument("--side-by-side", type=int, default=1, metavar="N",
                        help="N runs of each case at once (the long runs' setting: two "
                             "on a 2-core machine), each with update_threads=null")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    parser.add_argument("overrides", nargs="*", help="extra recipe overrides for both")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.batches < 1 or args.side_by_side < 1:
        parser.error(f"--rounds, --batches and --side-by-side must be ≥ 1, got "
                     f"{args.rounds}, {args.batches} and {args.side_by_side}")
    all_cores = [b for b in BACKENDS if b.endswith("_update_all_cores")]
    if args.cases is None:
        args.cases = [b for b in BACKENDS if args.side_by_side == 1 or b not in all_cores]
    cases = ["gymnasium", *(b for b in args.cases if b != "gymnasium")]
    if args.side_by_side > 1 and (clash := [b for b in cases if b in all_cores]):
        parser.error(f"--cases {' '.join(clash)}: side by side every run's update has one "
                     f"thread ({ONE_UPDATE_THREAD}), so they would time their partners "
                     f"without the _update_all_cores")
    stamp = git_commit(args.out)
    if args.side_by_side == 1:
        def measure(backend, r):
            return train_fps(backend, args.batches, r, args.overrides)
    else:
        def measure(backend, r):
            return side_by_side_fps(backend, args.batches, r, args.side_by_side,
                                    args.overrides)
    timed = paired_rounds(cases, measure, args.rounds, baseline="gymnasium")
    result = {"commit": stamp, "date": str(date.today()),
              "machine": f"{os.cpu_count()} cores, {platform.machine()}",
              "command": recorded_command("atari_backends.py", argv),
              "config": "recipes/trpo/config_atari.yaml", "batches_per_run": args.batches,
              "side_by_side": args.side_by_side, "median_fps": timed["median_fps"],
              "median_ratios": timed["median_ratios"], "ratios": timed["ratios"],
              "runs": timed["runs"]}
    if "ale_vector" in timed["ratios"]:  # the fields of the results before --cases
        result["paired_ratios"] = timed["ratios"]["ale_vector"]
        result["median_ratio"] = timed["median_ratios"]["ale_vector"]
    if (now := git_commit(args.out)) != stamp:
        result["note"] = f"HEAD moved during the runs (now {now})"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "atari_backends.json").write_text(json.dumps(result, indent=1) + "\n")
    for b, v in timed["ratios"].items():
        print(f"{b} ÷ gymnasium: {timed['median_ratios'][b]:.2f} (median of "
              f"{[round(x, 3) for x in v]})")
    return result


if __name__ == "__main__":
    main()
