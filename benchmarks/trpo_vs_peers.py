"""TRPO on CartPole-v1: this project against sb3-contrib (rl-zoo settings), one protocol.

    bash .ci/venv python benchmarks/trpo_vs_peers.py                 # 5 seeds, 100k frames
    bash .ci/venv python benchmarks/trpo_vs_peers.py --quick         # 1 seed, 30k frames
    bash .ci/venv python benchmarks/trpo_vs_peers.py --peer-python PATH/TO/python

Every run is a separate process with one torch thread, all in this one invocation, so
the ratios compare like with like on the same machine. Peers come from the ``bench``
extra (pip install -e ".[bench]"), or any interpreter given by --peer-python.
Writes benchmarks/results/trpo_cartpole.{jsonl,md,png}.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
from datetime import date
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from protocol import (  # noqa: E402
    EVAL_EPISODES,
    EVAL_INTERVAL,
    THRESHOLDS,
    bootstrap_ci,
    first_and_stable,
    iqm,
    median,
    missing_as,
)

ROOT = Path(__file__).resolve().parents[1]


def run_ours(seed: int, frames: int, work: Path) -> dict:
    run_dir = work / f"ours_seed{seed}"
    subprocess.run(
        [sys.executable, str(ROOT / "recipes" / "trpo" / "train.py"),
         f"hydra.run.dir={run_dir}", "preset=sample_efficient",  # the 8 envs it measured
         f"seed={seed}", f"collector.total_frames={frames}",
         f"eval.interval_frames={EVAL_INTERVAL}", f"eval.episodes={EVAL_EPISODES}",
         "threads=1", "logger.backend=none", "checkpoint.interval=0"],
        check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT,
    )
    s = json.loads((run_dir / "summary.json").read_text())
    return {"library": "torchrl_mirror", "algorithm": s["algorithm"], "env": s["env"],
            "seed": seed, "frames": s["frames"], "wall_s": s["wall_s"], "fps": s["fps"],
            "eval_curve": s["eval_curve"]}


def run_sb3(python: str, seed: int, frames: int, work: Path) -> dict:
    out = work / f"sb3_seed{seed}.json"
    subprocess.run([python, str(Path(__file__).parent / "peers" / "sb3_trpo.py"),
                    "--seed", str(seed), "--frames", str(frames), "--out", str(out)],
                   check=True, stdout=subprocess.DEVNULL, cwd=ROOT)
    return json.loads(out.read_text())


def summarise(runs: list[dict], threshold: float, budget: int) -> dict:
    firsts, stables = zip(*(first_and_stable(r["eval_curve"], threshold) for r in runs),
                          strict=True)
    stable = missing_as(stables, budget)
    fps = [r["fps"] for r in runs]
    return {
        "runs": len(runs),
        "first": list(firsts), "stable": list(stables),
        "stable_median": median(stable), "stable_iqm": iqm(stable),
        "stable_median_ci": bootstrap_ci(stable),
        "final_median": median([r["eval_curve"][-1][1] for r in runs]),
        "fps_median": median(fps), "fps_ci": bootstrap_ci(fps),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--quick", action="store_true", help="1 seed, 30k frames")
    parser.add_argument("--peer-python", default=sys.executable)
    parser.add_argument("--skip-peers", action="store_true")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args()
    if args.quick:
        args.seeds, args.frames = args.seeds[:1], 30_000
    threshold = THRESHOLDS["CartPole-v1"]
    results: dict[str, list[dict]] = {"torchrl_mirror": [], "sb3-contrib": []}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for seed in args.seeds:  # interleave libraries so drift hits both alike
            results["torchrl_mirror"].append(run_ours(seed, args.frames, work))
            if not args.skip_peers:
                results["sb3-contrib"].append(run_sb3(args.peer_python, seed, args.frames, work))
            print(f"seed {seed} done", flush=True)
    results = {k: v for k, v in results.items() if v}
    stats = {k: summarise(v, threshold, args.frames) for k, v in results.items()}

    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "trpo_cartpole.jsonl", "w") as f:
        for lib, runs in results.items():
            for r in runs:
                for frame, ret in r["eval_curve"]:
                    f.write(json.dumps({"library": lib, "seed": r["seed"], "frames": frame,
                                        "eval_return": ret}) + "\n")
    ours = stats["torchrl_mirror"]
    lines = [
        f"TRPO on CartPole-v1, {len(args.seeds)} seed(s), {args.frames:,} frames, one torch "
        f"thread per run, {date.today()}, {platform.processor() or platform.machine()}, "
        f"python {platform.python_version()}. Threshold {threshold:g}; runs that never "
        f"stay above it count as {args.frames:,} frames.",
        "",
        "| library | frames to stable ≥ 475: median [95% CI] | IQM | first ≥ 475 per seed | "
        "final return (median) | frames/s: median [95% CI] | our frames/s ÷ theirs |",
        "|---|---|---|---|---|---|---|",
    ]
    for lib, st in stats.items():
        lo, hi = st["stable_median_ci"]
        flo, fhi = st["fps_ci"]
        ratio = ours["fps_median"] / st["fps_median"]
        lines.append(
            f"| {lib} | {st['stable_median']:,.0f} [{lo:,.0f}, {hi:,.0f}] | "
            f"{st['stable_iqm']:,.0f} | {st['first']} | {st['final_median']:.1f} | "
            f"{st['fps_median']:,.0f} [{flo:,.0f}, {fhi:,.0f}] | {ratio:.2f} |"
        )
    lines.append("")
    lines.append("Command: `bash .ci/venv python benchmarks/trpo_vs_peers.py "
                 + ("--quick" if args.quick else "") + "`.")
    (args.out / "trpo_cartpole.md").write_text("\n".join(lines) + "\n")

    fig, ax = plt.subplots(figsize=(6, 4))
    colors = {"torchrl_mirror": "tab:orange", "sb3-contrib": "tab:blue"}
    for lib, runs in results.items():
        for i, r in enumerate(runs):
            f, v = zip(*r["eval_curve"], strict=True)
            ax.plot(f, v, color=colors[lib], alpha=0.6, label=lib if i == 0 else None)
    ax.axhline(threshold, color="grey", ls=":", lw=0.8)
    ax.set(xlabel="environment frames", ylabel="deterministic eval return (10 episodes)",
           title="TRPO, CartPole-v1")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / "trpo_cartpole.png", dpi=110)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
