"""A3C's scaling with asynchronous workers: training frames/s of recipes/a3c with 1 and
with 2 Hogwild workers on this machine (issue 8's target: 2 workers ≥ 1.6× 1 worker).

    bash .ci/venv python benchmarks/a3c_workers.py
    bash .ci/venv python benchmarks/a3c_workers.py --frames 30000 --repeats 1 --workers 1,2,4

Runs alternate (1, 2, 1, 2, ...) so that drifting load affects both alike; each run is a
fresh process, and frames/s is the recipe's own (training time only: worker start-up and
evaluation excluded). Writes benchmarks/results/a3c_workers.{json,md}.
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

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from protocol import recipe_summary  # noqa: E402


def run_once(workers: int, frames: int, extra: list[str]) -> dict:
    summary = recipe_summary(
        ROOT / "recipes" / "a3c" / "train.py",
        [f"workers={workers}", f"collector.total_frames={frames}",
         "eval.interval_frames=1000000", "logger.backend=none", "checkpoint.interval_frames=0",
         *extra],
        cwd=ROOT, env={"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"},
        label=f"a3c workers={workers}")
    return {"workers": workers, "frames": summary["frames"], "wall_s": summary["wall_s"],
            "fps": summary["fps"], "updates_per_worker": summary["updates_per_worker"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("overrides", nargs="*", help="extra recipe overrides (key=value)")
    args = parser.parse_args()
    counts = [int(w) for w in args.workers.split(",")]
    runs = []
    for repeat in range(args.repeats):
        for workers in counts:
            result = run_once(workers, args.frames, args.overrides)
            runs.append({**result, "repeat": repeat})
            print(f"repeat {repeat}: {workers} worker(s) {result['fps']:,.0f} frames/s")
    fps = {w: statistics.median(r["fps"] for r in runs if r["workers"] == w) for w in counts}
    base = fps[counts[0]]
    result = {
        "date": date.today().isoformat(), "machine": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(), "frames": args.frames, "overrides": args.overrides,
        "median_fps": fps, "ratio_to_first": {w: fps[w] / base for w in counts}, "runs": runs,
    }
    out = HERE / "results"
    out.mkdir(exist_ok=True)
    (out / "a3c_workers.json").write_text(json.dumps(result, indent=1))
    lines = [
        "# A3C frames/s against the number of Hogwild workers",
        "",
        f"`bash .ci/venv python benchmarks/a3c_workers.py` on {result['date']}, "
        f"{result['cpus']} CPUs, {args.frames:,} frames per run, median of {args.repeats} "
        f"alternating runs, CartPole-v1 recipe defaults {' '.join(args.overrides)}.",
        "",
        f"| workers | frames/s | × {counts[0]} worker |",
        "|---|---|---|",
        *[f"| {w} | {fps[w]:,.0f} | {fps[w] / base:.2f} |" for w in counts],
        "",
        "Target (issue 8): 2 workers ≥ 1.6× 1 worker on this 2-core machine.",
    ]
    (out / "a3c_workers.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
