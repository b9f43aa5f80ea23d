"""A recipe's training speed at an earlier commit against the working tree, paired per round.

    bash .ci/venv python benchmarks/commit_speed.py --baseline 148681f --recipe reps
    bash .ci/venv python benchmarks/commit_speed.py --baseline HEAD~3 --recipe trpo \\
        --frames 20480 --rounds 3 -- env=acrobot

An issue that asks for "3× today's frames/s" compares two versions of this project, not
two libraries. This script checks the ``--baseline`` commit out into a temporary git
worktree (removed at the end) and runs ``recipes/<recipe>/train.py`` from it and from
this tree, alternately, ``--rounds`` times each, with the same Hydra overrides and the
same Python (the baseline's package is imported from its worktree through
``PYTHONPATH``, ahead of this tree's editable install). The order within a round flips
from round to round. Every run has one torch thread (``threads=1``), ``--frames``
frames, an evaluation only at 0 and at the end (2 episodes), no logger and no
checkpoint, so frames/s (the recipe's own, from summary.json: training time, evaluation
excluded) times the training loop. The ratio current ÷ baseline of one round cancels most
of a shared machine's drift; the reported ratio is the median over rounds.

Each tree runs its own recipe defaults (``--config-name``, default ``config``): the
comparison is "the default run then against the default run now". Overrides after
``--`` go to both and must exist in both trees' configs.

Writes commit_speed_<recipe>.json (both commits, the command, every run) into --out
(default benchmarks/results). Reported, never asserted.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from protocol import recipe_summary, recorded_command, write_result  # noqa: E402
from run import git_commit, machine  # noqa: E402

RECIPES = ("trpo", "reps", "a3c", "mdpo")


def resolve_commit(ref: str) -> str:
    """The full hash of ``ref`` in this repository, or a one-line error naming it."""
    proc = subprocess.run(["git", "rev-parse", "--verify", "--quiet", f"{ref}^{{commit}}"],
                          cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"--baseline: {ref!r} is not a commit of this repository")
    return proc.stdout.strip()


def train_fps(tree: Path, recipe: str, config_name: str, frames: int, seed: int,
              overrides: list[str]) -> dict:
    """One run of ``tree``'s recipe with ``tree``'s package first on the path."""
    path = os.pathsep.join([str(tree), *filter(None, [os.environ.get("PYTHONPATH")])])
    summary = recipe_summary(
        tree / "recipes" / recipe / "train.py",
        ["--config-name", config_name, f"seed={seed}", "threads=1",
         f"collector.total_frames={frames}", f"eval.interval_frames={frames}",
         "eval.episodes=2", "logger.backend=none", "checkpoint.interval=0", *overrides],
        cwd=tree, env={"PYTHONPATH": path}, label=f"{tree.name}: {recipe}")
    return {"seed": seed, "frames": summary["frames"], "fps": summary["fps"],
            "wall_s": summary["wall_s"]}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, help="a commit (hash, tag, HEAD~n)")
    parser.add_argument("--recipe", choices=RECIPES, required=True)
    parser.add_argument("--config-name", default="config")
    parser.add_argument("--frames", type=int, default=40_960, help="frames per run")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides for both trees")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.frames < 1:
        raise SystemExit(f"--rounds and --frames must be ≥ 1, got {args.rounds} and "
                         f"{args.frames}")
    baseline = resolve_commit(args.baseline)
    stamp = git_commit(args.out)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        worktree = Path(tmp) / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", "--quiet", str(worktree),
                        baseline], cwd=ROOT, check=True)
        try:
            trees = {"baseline": worktree, "current": ROOT}
            for r in range(args.rounds):
                order = ("baseline", "current") if r % 2 == 0 else ("current", "baseline")
                for name in order:
                    run = train_fps(trees[name], args.recipe, args.config_name,
                                    args.frames, r, args.overrides)
                    runs.append({"tree": name, "round": r} | run)
                    print(f"round {r}: {name} {run['fps']:,.0f} frames/s", flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(worktree)],
                           cwd=ROOT, check=False)
    fps = {name: [x["fps"] for x in runs if x["tree"] == name]
           for name in ("baseline", "current")}
    paired = [c / b for b, c in zip(fps["baseline"], fps["current"], strict=True)]
    result = {"commit": stamp, "baseline_commit": baseline, "date": str(date.today()),
              "machine": machine(),
              "command": recorded_command("commit_speed.py",
                                          sys.argv[1:] if argv is None else argv),
              "recipe": args.recipe, "config_name": args.config_name,
              "frames_per_run": args.frames, "overrides": args.overrides,
              "median_fps": {k: statistics.median(v) for k, v in fps.items()},
              "paired_ratios": paired, "median_ratio": statistics.median(paired),
              "runs": runs}
    md = (f"{args.recipe} (`recipes/{args.recipe}/{args.config_name}.yaml`, "
          f"{args.frames:,} frames per run, one torch thread): this tree at {stamp[:12]} "
          f"÷ {baseline[:12]}, {result['date']}, {result['machine']['cpu']}, "
          f"`{result['command']}`.\n\n| round | baseline frames/s | current frames/s | "
          f"current ÷ baseline |\n|---|---|---|---|\n")
    for r, ratio in enumerate(paired):
        md += f"| {r} | {fps['baseline'][r]:,.0f} | {fps['current'][r]:,.0f} | {ratio:.2f} |\n"
    md += f"\nMedian of the paired ratios: **{result['median_ratio']:.2f}**.\n"
    write_result(args.out, f"commit_speed_{args.recipe}", result, md)
    return result


if __name__ == "__main__":
    main()
