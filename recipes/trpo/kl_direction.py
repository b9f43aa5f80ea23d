"""The report's experiment: does the direction of TRPO's KL bound change what the agent learns?

Runs recipes/trpo/train.py as one Hydra multirun over loss.kl_direction=forward
(KL(π_old‖π), the TRPO paper) and =reverse (KL(π‖π_old), the unified view) and several
seeds, on the recipe's launcher (joblib, one job per core), then plots, for each
direction, the evaluation return, the policy's mean entropy and the share of each action
over training (the report saw the forward direction collapse toward moving left on
Breakout). Writes kl_direction.png and kl_direction.json to --out.

    python recipes/trpo/kl_direction.py --seeds 0 1 2 --out outputs/kl_direction/cartpole \\
        -- collector.total_frames=50000
    python recipes/trpo/kl_direction.py --config-name config_atari --seeds 0 \\
        --out outputs/kl_direction/breakout
    python recipes/trpo/kl_direction.py --plot-only RUN_DIR [RUN_DIR ...] --out DIR

Arguments after ``--`` are passed to every training run as overrides.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TRAIN = Path(__file__).with_name("train.py")
DIRECTIONS = ("forward", "reverse")
COLORS = {"forward": "tab:blue", "reverse": "tab:orange"}


def run_all(config: str, seeds: list[int], out: Path, overrides: list[str]) -> list[Path]:
    """One Hydra multirun of train.py over directions × seeds, on the recipe's launcher
    (joblib: one job per core; pass ``hydra/launcher=ray`` after ``--`` for a Ray
    cluster). Job folders are ``out/<direction>_seed<seed>``."""
    cmd = [sys.executable, str(TRAIN), "--config-name", config, "--multirun",
           f"hydra.sweep.dir={out}", "hydra.sweep.subdir=${loss.kl_direction}_seed${seed}",
           f"loss.kl_direction={','.join(DIRECTIONS)}",
           f"seed={','.join(str(seed) for seed in seeds)}", *overrides]
    print("running", " ".join(cmd[1:]), flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return [out / f"{direction}_seed{seed}" for direction in DIRECTIONS for seed in seeds]


def load(run_dir: Path) -> dict:
    """A finished run's summary.json, or — for a run still going or stopped — the same
    fields from its latest checkpoint."""
    if (run_dir / "summary.json").exists():
        summary = json.loads((run_dir / "summary.json").read_text())
    else:
        import torch

        latest = sorted((run_dir / "checkpoints").glob("*.pt"))[-1]
        state = torch.load(latest, map_location="cpu", weights_only=True)
        returns = [r for _, r in state["eval_curve"]]
        summary = {
            "algorithm": f"trpo ({state['config']['loss']['kl_direction']} KL)",
            "env": state["config"]["env"]["id"], "frames": state["frames"],
            "eval_curve": state["eval_curve"], "behaviour": state["behaviour"],
            "final_eval_return": returns[-1], "best_eval_return": max(returns),
            "unfinished": f"from {latest.name}",
        }
    direction = "reverse" if "reverse" in summary["algorithm"] else "forward"
    config = run_dir / "config.yaml"
    policy = "mode"  # the recipes' default evaluation: the deterministic policy
    if config.exists():
        from omegaconf import OmegaConf

        policy = OmegaConf.load(config).get("eval", {}).get("policy", "mode")
    return {"dir": str(run_dir), "direction": direction, "eval_policy": policy, **summary}


def plot(runs: list[dict], path: Path, action_names: list[str] | None) -> None:
    fig, axes = plt.subplots(1, 4, figsize=(19, 3.8))
    for run in runs:
        color = COLORS[run["direction"]]
        frames, returns = zip(*run["eval_curve"], strict=True)
        axes[0].plot(frames, returns, color=color, alpha=0.8, label=run["direction"])
        b = run["behaviour"]
        axes[1].plot([x["frames"] for x in b], [x["policy_entropy"] for x in b], color=color,
                     alpha=0.8, label=run["direction"])
    policies = {run["eval_policy"] for run in runs}
    which = {"mode": "deterministic", "sample": "sampled"}.get(policies.pop()) if len(
        policies) == 1 else None
    axes[0].set(title=f"evaluation return ({which} policy)" if which else "evaluation return",
                xlabel="frames")
    axes[1].set(title="mean policy entropy (nats)", xlabel="frames")
    for ax, direction in zip(axes[2:], DIRECTIONS, strict=True):
        chosen = [r for r in runs if r["direction"] == direction]
        if not chosen or chosen[0]["behaviour"][0]["action_shares"] is None:
            ax.set_visible(False)
            continue
        b = chosen[0]["behaviour"]
        shares = list(zip(*[x["action_shares"] for x in b], strict=True))
        names = action_names or [f"action {i}" for i in range(len(shares))]
        ax.stackplot([x["frames"] for x in b], shares, labels=names[: len(shares)], alpha=0.85)
        ax.set(title=f"action shares, {direction} KL ({Path(chosen[0]['dir']).name})",
               xlabel="frames", ylim=(0, 1))
        ax.legend(fontsize=7, loc="upper right")
    for ax in axes[:2]:
        handles, labels = ax.get_legend_handles_labels()
        unique = dict(zip(labels, handles, strict=True))
        ax.legend(unique.values(), unique.keys(), fontsize=8)
    env = runs[0]["env"] if runs else ""
    fig.suptitle(f"TRPO on {env}: KL(π_old‖π) (forward) against KL(π‖π_old) (reverse)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    argv = sys.argv[1:]
    overrides = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[: argv.index("--")] if "--" in argv else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config-name", default="config")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--plot-only", type=Path, nargs="+", default=None,
                        help="plot finished run folders instead of training")
    parser.add_argument("--action-names", nargs="+", default=None,
                        help="e.g. NOOP FIRE RIGHT LEFT for Breakout")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    run_dirs = args.plot_only or run_all(args.config_name, args.seeds, args.out, overrides)
    runs = [load(d) for d in run_dirs]
    plot(runs, args.out / "kl_direction.png", args.action_names)
    table = {
        d: {
            "final_eval_return": [r["final_eval_return"] for r in runs if r["direction"] == d],
            "best_eval_return": [r["best_eval_return"] for r in runs if r["direction"] == d],
            "final_policy_entropy": [r["behaviour"][-1]["policy_entropy"]
                                     for r in runs if r["direction"] == d],
        }
        for d in DIRECTIONS
    }
    (args.out / "kl_direction.json").write_text(json.dumps(
        {"runs": [r["dir"] for r in runs], "by_direction": table}, indent=1))
    print(json.dumps(table, indent=1))
    print(f"wrote {args.out / 'kl_direction.png'}")


if __name__ == "__main__":
    main()
