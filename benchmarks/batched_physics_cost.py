"""What ``env.physics=batched`` saves: gymnasium's copy-by-copy step against one NumPy
call for all copies, on the raw vector env and in the TRPO recipe, in one invocation.

    bash .ci/venv python benchmarks/batched_physics_cost.py            # 3 rounds
    bash .ci/venv python benchmarks/batched_physics_cost.py --rounds 1 --steps 200 --frames 0

- raw: microseconds per copy and step of a ``SyncVectorEnv`` of gymnasium's envs and of
  :class:`~torchrl_mirror.envs.batched_physics.BatchedPhysicsVectorEnv`, the TRPO configs'
  copies (Acrobot-v1 32, Pendulum-v1 128), ``--steps`` steps with random actions, finished
  copies reset by mask as TorchRL does;
- recipe: the frames/s of ``recipes/trpo/train.py --config-name config_acrobot`` and
  ``config_pendulum`` with ``env.physics=gymnasium`` and ``batched``, ``--frames`` frames
  each (evaluation only at the start and the end, which frames/s excludes), whose
  evaluation curves must be equal, since the transitions are (the script checks it).

Within a round the two ways alternate order, and each ratio pairs one round's two
measurements, seconds apart, so a shared machine's drift cancels; the reported ratio is
the median over rounds. One torch thread. Writes ``batched_physics_cost.{json,md}`` into
``--out`` (default benchmarks/results). Reported, never asserted.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from datetime import date
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from protocol import recipe_summary, recorded_command, write_result  # noqa: E402
from run import git_commit, machine  # noqa: E402

from torchrl_mirror.envs.batched_physics import make_batched_vector_env  # noqa: E402

CASES = {"Acrobot-v1": ("config_acrobot", 32), "Pendulum-v1": ("config_pendulum", 128)}
WAYS = ("gymnasium", "batched")


def raw_us_per_copy_step(env_id: str, copies: int, way: str, steps: int) -> float:
    vector = (make_batched_vector_env(env_id, copies) if way == "batched" else
              SyncVectorEnv([lambda: gym.make(env_id)] * copies,
                            autoreset_mode=AutoresetMode.DISABLED))
    vector.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = [rng.integers(0, 3, copies) if env_id == "Acrobot-v1" else
               rng.uniform(-2, 2, (copies, 1)).astype(np.float32) for _ in range(64)]
    start = time.perf_counter()
    for k in range(steps):
        _, _, terminated, truncated, _ = vector.step(actions[k % 64])
        if (done := terminated | truncated).any():
            vector.reset(options={"reset_mask": done})
    return (time.perf_counter() - start) / (steps * copies) * 1e6


def recipe_run(config: str, way: str, frames: int) -> dict:
    summary = recipe_summary(
        ROOT / "recipes" / "trpo" / "train.py",
        ["--config-name", config, f"env.physics={way}", "threads=1",
         f"collector.total_frames={frames}", f"eval.interval_frames={frames}",
         "logger.backend=none", "checkpoint.interval=0"],
        cwd=ROOT, label=f"{config} env.physics={way}")
    return {"fps": summary["fps"], "eval_curve": summary["eval_curve"]}


def to_markdown(result: dict) -> str:
    lines = ["# Batched physics: gymnasium's copy-by-copy step against one NumPy call\n",
             f"`{result['command']}` on {result['date']}, commit {result['commit']}, "
             f"{result['machine']['cpu']}, one torch thread, {result['rounds']} rounds "
             "(the two ways alternating; ratios are medians of paired rounds).\n",
             "| env | copies | raw µs per copy-step, gymnasium | batched | speed-up | "
             "TRPO recipe frames/s, gymnasium | batched | ratio | evaluation curves equal |",
             "|---|---|---|---|---|---|---|---|---|"]
    for row in result["rows"]:
        recipe = row.get("recipe")
        tail = (f"{recipe['median_fps']['gymnasium']:,.0f} | "
                f"{recipe['median_fps']['batched']:,.0f} | {recipe['ratio']:.2f} | "
                f"{'yes' if recipe['curves_equal'] else '**no**'} |"
                if recipe else "— | — | — | — |")
        lines.append(f"| {row['env']} (`{row['config']}`) | {row['copies']} | "
                     f"{row['raw_us']['gymnasium']:.2f} | {row['raw_us']['batched']:.2f} | "
                     f"{row['raw_speedup']:.2f} | " + tail)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=1000, help="raw vector steps per round")
    parser.add_argument("--frames", type=int, default=40960,
                        help="recipe frames per run (0: the raw comparison only)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.steps < 1 or args.frames < 0:
        parser.error("--rounds and --steps must be ≥ 1 and --frames ≥ 0")
    import torch

    torch.set_num_threads(1)
    stamp = git_commit(args.out)
    rows = []
    for env_id, (config, copies) in CASES.items():
        raw = {w: [] for w in WAYS}
        fps = {w: [] for w in WAYS}
        curves = {w: [] for w in WAYS}
        for r in range(args.rounds):
            for way in (WAYS if r % 2 == 0 else WAYS[::-1]):
                raw[way].append(raw_us_per_copy_step(env_id, copies, way, args.steps))
                if args.frames:
                    run = recipe_run(config, way, args.frames)
                    fps[way].append(run["fps"])
                    curves[way].append(run["eval_curve"])
            print(f"{env_id} round {r}: raw µs {raw['gymnasium'][-1]:.2f} / "
                  f"{raw['batched'][-1]:.2f}"
                  + (f", recipe {fps['gymnasium'][-1]:,.0f} / {fps['batched'][-1]:,.0f} "
                     "frames/s" if args.frames else ""), flush=True)
        row = {"env": env_id, "config": config, "copies": copies, "raw_us_rounds": raw,
               "raw_us": {w: statistics.median(v) for w, v in raw.items()},
               "raw_speedup": statistics.median(
                   g / b for g, b in zip(raw["gymnasium"], raw["batched"], strict=True))}
        if args.frames:
            row["recipe"] = {
                "frames": args.frames, "fps_rounds": fps,
                "median_fps": {w: statistics.median(v) for w, v in fps.items()},
                "ratio": statistics.median(
                    b / g for g, b in zip(fps["gymnasium"], fps["batched"], strict=True)),
                "curves_equal": all(c == curves["gymnasium"][0]
                                    for w in WAYS for c in curves[w])}
        rows.append(row)
    result = {"commit": stamp, "date": str(date.today()), "machine": machine(),
              "command": recorded_command("batched_physics_cost.py",
                                          sys.argv[1:] if argv is None else argv),
              "rounds": args.rounds, "steps": args.steps, "rows": rows}
    if (now := git_commit(args.out)) != stamp:
        result["note"] = f"HEAD moved during the runs (now {now})"
    write_result(args.out, "batched_physics_cost", result, to_markdown(result))
    return result


if __name__ == "__main__":
    main()
