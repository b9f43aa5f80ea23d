"""Training frames/s with the update on one torch thread against every core
(``update_threads=null`` against ``=0``), in one invocation.

    bash .ci/venv python benchmarks/update_threads.py --recipe mdpo --config config_minatar
    bash .ci/venv python benchmarks/update_threads.py --recipe trpo --config config_minatar \\
        --rounds 1 --batches 2          # a smoke run

Runs ``recipes/<recipe>/train.py --config-name <config>`` with ``threads=1`` (the
collection on one torch thread) and ``update_threads=null`` (the update too) or
``update_threads=0`` (the update, GAE and the critic fit on one thread per core), the two
alternating, ``--rounds`` times each, every run ``--batches`` iterations of the config's
``collector.frames_per_batch`` frames. Evaluation is limited to the first and last (2
episodes, 200 steps) and logging and checkpoints are off, so frames/s (the recipe's own:
summary.json's training time) times the training loop. The ratio all cores ÷ one thread
is taken within each round, seconds apart, and the reported ratio is the median over
rounds. Extra recipe overrides go after ``--``.

Writes update_threads_<recipe>_<config>.json (with the commit and command) into --out
(default benchmarks/results). Reported, never asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from protocol import paired_rounds, recipe_summary, recorded_command  # noqa: E402
from run import git_commit  # noqa: E402

VARIANTS = {"one_thread": "update_threads=null", "all_cores": "update_threads=0"}


def frames_per_batch(recipe: str, config: str, overrides: list[str]) -> int:
    """The config's ``collector.frames_per_batch``, composed as train.py composes it."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(str(ROOT / "recipes" / recipe), version_base=None):
        return int(compose(config, overrides=overrides).collector.frames_per_batch)


def train_fps(recipe: str, config: str, variant: str, batches: int, seed: int,
              extra: list[str]) -> dict:
    """One recipe run: its summary's frames/s and the thread counts it resolved."""
    frames = frames_per_batch(recipe, config, extra) * batches
    summary = recipe_summary(
        ROOT / "recipes" / recipe / "train.py",
        ["--config-name", config, VARIANTS[variant], f"seed={seed}", "threads=1",
         f"collector.total_frames={frames}", f"eval.interval_frames={frames}",
         "eval.episodes=2", "eval.max_steps=200", "logger.backend=none",
         "checkpoint.interval=0", *extra], cwd=ROOT, label=f"{recipe} {variant}")
    return {"variant": variant, "seed": seed, "frames": summary["frames"],
            "fps": summary["fps"], "threads": summary.get("threads")}


def main(argv: list[str] | None = None) -> dict:
    argv = sys.argv[1:] if argv is None else argv
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    own = argv[: argv.index("--")] if "--" in argv else argv
    parser = argparse.ArgumentParser(prog="update_threads.py",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--recipe", choices=("trpo", "mdpo"), default="mdpo")
    parser.add_argument("--config", default="config_minatar")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--batches", type=int, default=6, help="iterations per run")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(own)
    if args.rounds < 1 or args.batches < 1:
        parser.error(f"--rounds and --batches must be ≥ 1, got {args.rounds} and "
                     f"{args.batches}")
    stamp = git_commit(args.out)
    timed = paired_rounds(
        list(VARIANTS), lambda variant, r: train_fps(args.recipe, args.config, variant,
                                                     args.batches, r, extra),
        args.rounds, baseline="one_thread")
    ratios, median = timed["ratios"]["all_cores"], timed["median_ratios"]["all_cores"]
    result = {"commit": stamp, "date": str(date.today()),
              "machine": f"{os.cpu_count()} cores, {platform.machine()}",
              "command": recorded_command("update_threads.py", argv),
              "recipe": args.recipe, "config": f"recipes/{args.recipe}/{args.config}.yaml",
              "batches_per_run": args.batches, "median_fps": timed["median_fps"],
              "paired_ratios": ratios, "median_ratio": median,
              "runs": timed["runs"]}
    if (now := git_commit(args.out)) != stamp:
        result["note"] = f"HEAD moved during the runs (now {now})"
    args.out.mkdir(parents=True, exist_ok=True)
    name = f"update_threads_{args.recipe}_{args.config}.json"
    (args.out / name).write_text(json.dumps(result, indent=1) + "\n")
    print(f"all cores ÷ one thread: {median:.2f} (median of "
          f"{[round(x, 3) for x in ratios]})")
    return result


if __name__ == "__main__":
    main()
