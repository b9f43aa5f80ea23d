"""Cost of one exact step of each kind as |X| grows (|A| = 10), one torch thread.

    bash .ci/venv python benchmarks/exact_step_cost.py            # |X| in 10, 100, 1000
    bash .ci/venv python benchmarks/exact_step_cost.py --sizes 10 100 --repeats 3

Each timing is the median of ``--repeats`` runs of one step from a random full-support
policy on a Garnet (branching 5, teleport 0.05) with step size 1. Writes
benchmarks/results/exact_step_cost.{json,md}. Target (issue 2): an exact D_C step on
|X| = 1000 in under 1 s. Reported, never asserted.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import time
from datetime import date
from pathlib import Path

import torch

from torchrl_mirror.exact import FiniteMDP, dual_averaging_step, mirror_descent_step

STEPS = {
    "MD D_S (REPS)": lambda mdp, pi: mirror_descent_step(mdp, pi, 1.0, "shannon"),
    "MD D_C (TRPO exact)": lambda mdp, pi: mirror_descent_step(mdp, pi, 1.0, "conditional"),
    "MD D_C linearized": lambda mdp, pi: mirror_descent_step(
        mdp, pi, 1.0, "conditional", linearized=True
    ),
    "DA R_C": lambda mdp, pi: dual_averaging_step(mdp, 1.0, "conditional"),
    "DA R_S": lambda mdp, pi: dual_averaging_step(mdp, 1.0, "shannon"),
    "evaluate (Poisson solve)": lambda mdp, pi: mdp.evaluate(pi),
    "LP optimum (HiGHS)": lambda mdp, pi: mdp.solve(),
}


def time_step(fn, mdp, pi, repeats: int) -> float:
    fn(mdp, pi)  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn(mdp, pi)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000])
    parser.add_argument("--n-actions", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--lp-max-states",
        type=int,
        default=100,
        help="skip the HiGHS LP above this |X| (a teleport Garnet's LP is dense: "
        "|X|·|A|·|X| non-zeros, minutes at |X|=1000)",
    )
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    seconds: dict[str, dict[int, float]] = {name: {} for name in STEPS}
    for n_states in args.sizes:
        mdp = FiniteMDP.garnet(n_states, args.n_actions, branching=min(5, n_states), seed=0)
        g = torch.Generator().manual_seed(0)
        pi = torch.softmax(torch.randn(n_states, args.n_actions, generator=g).double(), -1)
        for name, fn in STEPS.items():
            if name.startswith("LP") and n_states > args.lp_max_states:
                seconds[name][n_states] = float("nan")
                continue
            seconds[name][n_states] = time_step(fn, mdp, pi, args.repeats)
            print(
                f"|X|={n_states:5d} {name:26s} {seconds[name][n_states] * 1e3:10.2f} ms",
                flush=True,
            )

    sizes = args.sizes
    lines = [
        f"One exact step, |A| = {args.n_actions}, Garnet branching 5, median of "
        f"{args.repeats}, {args.threads} torch thread(s). {date.today()}, "
        f"{platform.processor() or platform.machine()}, torch {torch.__version__}.",
        "",
        "| step | " + " | ".join(f"|X|={n}" for n in sizes) + " | growth exponent |",
        "|---" * (len(sizes) + 2) + "|",
    ]
    for name, by_size in seconds.items():
        cells = [
            f"{by_size[n] * 1e3:.1f} ms" if not math.isnan(by_size[n]) else "skipped"
            for n in sizes
        ]
        measured = [n for n in sizes if not math.isnan(by_size[n])]
        lo, hi = measured[-2:] if len(measured) > 1 else (measured[0], measured[0])
        exponent = (
            math.log(by_size[hi] / by_size[lo]) / math.log(hi / lo) if hi != lo else float("nan")
        )
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {exponent:.2f} |")
    lines += [
        "",
        "growth exponent: log(t(|X|_max) / t(|X|_prev)) / log(|X|_max / |X|_prev), i.e. "
        "t ∝ |X|^exponent between the two largest measured sizes. The LP is skipped above "
        f"|X| = {args.lp_max_states}: with the teleport every P(y|x,a) > 0, so HiGHS gets a "
        "dense constraint matrix (|X|²|A| non-zeros).",
    ]
    table = "\n".join(lines) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "exact_step_cost.md").write_text(table)
    (args.out / "exact_step_cost.json").write_text(
        json.dumps({"seconds": seconds,  # no machine path: the settings only
                    "args": {k: v for k, v in vars(args).items() if k != "out"}}, indent=1)
    )
    print(table)


if __name__ == "__main__":
    main()
