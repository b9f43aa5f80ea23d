"""Breakout TRPO training speed on the two Atari backends, in one invocation.

    bash .ci/venv python benchmarks/atari_backends.py                 # 3 rounds × 3 batches
    bash .ci/venv python benchmarks/atari_backends.py --rounds 1 --batches 2   # a smoke run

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

Writes atari_backends.json (with the commit and command) into --out (default
benchmarks/results). Reported, never asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from protocol import recipe_summary, recorded_command  # noqa: E402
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


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--batches", type=int, default=3, help="TRPO iterations per run")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    parser.add_argument("overrides", nargs="*", help="extra recipe overrides for both")
    args = parser.parse_args(argv)
    stamp = git_commit(args.out)
    runs = []
    for r in range(args.rounds):
        for backend in BACKENDS:
            runs.append(train_fps(backend, args.batches, r, args.overrides))
            print(f"round {r}: {backend} {runs[-1]['fps']:,.0f} frames/s", flush=True)
    fps = {b: [x["fps"] for x in runs if x["backend"] == b] for b in BACKENDS}
    ratios = {b: [a / g for a, g in zip(fps[b], fps["gymnasium"], strict=True)]
              for b in BACKENDS if b != "gymnasium"}
    paired = ratios["ale_vector"]
    result = {"commit": stamp, "date": str(date.today()),
              "machine": f"{os.cpu_count()} cores, {platform.machine()}",
              "command": recorded_command("atari_backends.py",
                                          sys.argv[1:] if argv is None else argv),
              "config": "recipes/trpo/config_atari.yaml", "batches_per_run": args.batches,
              "median_fps": {b: statistics.median(v) for b, v in fps.items()},
              "paired_ratios": paired, "median_ratio": statistics.median(paired),
              "median_ratios": {b: statistics.median(v) for b, v in ratios.items()},
              "runs": runs}
    if (now := git_commit(args.out)) != stamp:
        result["note"] = f"HEAD moved during the runs (now {now})"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "atari_backends.json").write_text(json.dumps(result, indent=1) + "\n")
    for b, v in ratios.items():
        print(f"{b} ÷ gymnasium: {statistics.median(v):.2f} (median of {v})")
    return result


if __name__ == "__main__":
    main()
