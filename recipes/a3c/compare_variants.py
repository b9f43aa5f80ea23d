"""A3C against Neu et al.'s dual averaging on a finite MDP, evaluated exactly.

Runs the three experiments of ``recipes/a3c/experiment/`` (A3C with β = 0.01, A3C with
β = 0.1, dual averaging) as one Hydra multirun of ``recipes/a3c/train.py --config-name
config_garnet``, on the recipe's launcher (joblib, as many jobs at once as the cores hold
2-worker runs), or reads finished runs with ``--from-runs``. It then plots the exact
average reward ρ(π) of each run against frames, with the LP optimum ρ* (HiGHS) for
reference. The multirun is the same as

    python recipes/a3c/train.py -cn config_garnet -m \
        +experiment=a3c,a3c_high_entropy,dual_averaging hydra.sweep.dir=OUT \
        'hydra.sweep.subdir=${hydra:runtime.choices.experiment}'

    python recipes/a3c/compare_variants.py --out outputs/a3c_variants
    python recipes/a3c/compare_variants.py --out DIR -- collector.total_frames=100000
    python recipes/a3c/compare_variants.py --out DIR -- hydra/launcher=ray
    python recipes/a3c/compare_variants.py --from-runs RUN_A RUN_B --figure FIGURE

Writes FIGURE.png and FIGURE.json (curves, ρ*, final gaps).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
EXPERIMENTS = ("a3c", "a3c_high_entropy", "dual_averaging")  # recipes/a3c/experiment/


def run_all(out: Path, overrides: list[str]) -> list[Path]:
    """One Hydra multirun over the experiments; job folders are ``out/<experiment>``."""
    cmd = [sys.executable, str(HERE / "train.py"), "--config-name", "config_garnet",
           "--multirun", f"hydra.sweep.dir={out}",
           "hydra.sweep.subdir=${hydra:runtime.choices.experiment}",
           f"+experiment={','.join(EXPERIMENTS)}", *overrides]
    print("running", " ".join(cmd[1:]), flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return [out / name for name in EXPERIMENTS]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("outputs/a3c_variants"))
    parser.add_argument("--from-runs", nargs="*", type=Path, default=None,
                        help="finished run folders to plot instead of training")
    parser.add_argument("--figure", type=Path, default=None,
                        help="figure path without suffix (default OUT/variants)")
    parser.add_argument("overrides", nargs="*", help="extra recipe overrides after --")
    args = parser.parse_args()
    folders = args.from_runs if args.from_runs is not None else run_all(args.out,
                                                                         args.overrides)
    summaries = [json.loads((f / "summary.json").read_text()) for f in folders]
    env_id = summaries[0]["env"]
    sys.path.insert(0, str(HERE.parents[1]))
    from torchrl_mirror.envs import parse_finite_id

    rho_star = parse_finite_id(env_id).solve().rho.item()
    labels = []
    for folder, summary in zip(folders, summaries, strict=True):
        config = (folder / "config.yaml").read_text()
        beta = next(line.split(":")[1].split("#")[0].strip() for line in config.splitlines()
                    if line.strip().startswith("entropy_coeff:"))
        labels.append(f"a3c (β = {beta})" if summary["algorithm"] == "a3c (a3c)"
                      else "dual averaging (η_k growing)")
    figure = args.figure or args.out / "variants"
    figure.parent.mkdir(parents=True, exist_ok=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.8))
    for label, summary in zip(labels, summaries, strict=True):
        frames, rho = zip(*summary["eval_curve"], strict=True)
        ax.plot(frames, rho, label=label)
    ax.axhline(rho_star, color="k", ls="--", lw=1, label="ρ* (LP optimum)")
    ax.set(xlabel="environment frames", ylabel="exact average reward ρ(π)", title=env_id)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(figure.with_suffix(".png"), dpi=110)
    record = {"env": env_id, "rho_star": rho_star, "runs": [
        {"label": label, "final": s["final_eval_return"],
         "relative_gap": (rho_star - s["final_eval_return"]) / rho_star,
         "frames": s["frames"], "fps": s["fps"], "eval_curve": s["eval_curve"]}
        for label, s in zip(labels, summaries, strict=True)]}
    figure.with_suffix(".json").write_text(json.dumps(record, indent=1))
    for run in record["runs"]:
        print(f"{run['label']}: ρ = {run['final']:.4f}, gap {run['relative_gap']:.2%}")


if __name__ == "__main__":
    main()
