"""Cost of one REPS step (``MirrorDescent(mode="closed_form")``) with and without the
per-batch cache of V's fixed features, on the CartPole recipe's shapes.

    bash .ci/venv python benchmarks/reps_step_cost.py
    bash .ci/venv python benchmarks/reps_step_cost.py --rounds 2 --batch 1024

The batch is ``--batch`` random CartPole-sized samples (4 inputs, 2 actions, ``next``
observations, rewards 1, terminations 2%); V is linear in 128 random Fourier features in
float64 and the policy an MLP of 64 × 64 (tanh), the defaults of ``recipes/reps/config.yaml``
(4 dual rounds of 50 L-BFGS iterations, 200 fit steps). Each round times one step with
the cache (``REPSDualLoss.cache_value_features``) and one with the features evaluated at
every call of the dual, in alternating order, from the same initial models; the two must
end at the same parameters (the script checks it). Writes
``benchmarks/results/reps_step_cost.{json,md}``. One torch thread. Reported, never
asserted.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import sys
import time
from datetime import date
from pathlib import Path
from unittest import mock

import torch
from tensordict import TensorDict
from torchrl.data import OneHot

sys.path.insert(0, str(Path(__file__).resolve().parent))
from protocol import recorded_command, write_result  # noqa: E402
from run import git_commit, machine  # noqa: E402

from torchrl_mirror.models import make_actor  # noqa: E402
from torchrl_mirror.objectives import (  # noqa: E402
    RandomFourierFeatures,
    REPSDualLoss,
    SurrogateLoss,
    linear_value_network,
)
from torchrl_mirror.optim import MirrorDescent  # noqa: E402


def cartpole_batch(n: int, seed: int = 0) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    return TensorDict({
        "observation": torch.randn(n, 4, generator=g),
        "action": torch.nn.functional.one_hot(torch.randint(0, 2, (n,), generator=g), 2),
        "next": {"observation": torch.randn(n, 4, generator=g), "reward": torch.ones(n, 1),
                 "terminated": torch.rand(n, 1, generator=g) < 0.02},
    }, [n])


def one_step(batch: TensorDict, cached: bool, fit_steps: int) -> tuple[float, torch.Tensor]:
    """Seconds of one REPS step from fixed initial models, and the parameters it ends at."""
    torch.manual_seed(0)
    actor = make_actor(4, OneHot(2), hidden=[64, 64])
    dual = REPSDualLoss(linear_value_network(RandomFourierFeatures(4, 128)).double(),
                        epsilon=0.5)
    step = MirrorDescent(SurrogateLoss(actor), mode="closed_form", dual=dual,
                         fit_steps=fit_steps, dual_iterations=50, dual_rounds=4)
    patch = (contextlib.nullcontext() if cached else
             mock.patch.object(REPSDualLoss, "cache_value_features", lambda self, td: False))
    with patch:
        start = time.perf_counter()
        step.step(batch)
        seconds = time.perf_counter() - start
    params = torch.cat([p.detach().reshape(-1).double()
                        for p in [*actor.parameters(), *dual.parameters()]])
    return seconds, params


def to_markdown(result: dict) -> str:
    s = result["median_s"]
    return (
        f"# One REPS step, V's features cached per batch or not\n\n"
        f"`{result['command']}` on {result['date']}, commit {result['commit']}, "
        f"{result['machine']['cpu']}, one torch thread; batch {result['batch']:,}, "
        f"{result['fit_steps']} fit steps, median of {result['rounds']} alternating rounds.\n\n"
        "| features | median s per step | speed-up |\n|---|---|---|\n"
        f"| evaluated at every call of the dual | {s['plain']:.3f} | 1.00 |\n"
        f"| cached once per batch | {s['cached']:.3f} | {result['speedup']:.2f} |\n\n"
        f"Largest parameter difference between the two: {result['max_parameter_gap']:.1e}.\n"
    )


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--batch", type=int, default=4096)
    parser.add_argument("--fit-steps", type=int, default=200)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.batch < 2 or args.fit_steps < 1:
        parser.error("--rounds and --fit-steps must be ≥ 1 and --batch ≥ 2")
    torch.set_num_threads(1)
    batch = cartpole_batch(args.batch)
    times: dict[str, list[float]] = {"plain": [], "cached": []}
    gap = 0.0
    for r in range(args.rounds):
        order = ("plain", "cached") if r % 2 == 0 else ("cached", "plain")
        ends = {}
        for way in order:
            seconds, ends[way] = one_step(batch.clone(), way == "cached", args.fit_steps)
            times[way].append(seconds)
        gap = max(gap, float((ends["plain"] - ends["cached"]).abs().max()))
    median = {way: statistics.median(t) for way, t in times.items()}
    result = {"date": date.today().isoformat(), "commit": git_commit(), "machine": machine(),
              "torch": torch.__version__, "rounds": args.rounds, "batch": args.batch,
              "fit_steps": args.fit_steps,
              "command": recorded_command("reps_step_cost.py",
                                          sys.argv[1:] if argv is None else argv),
              "seconds": times, "median_s": median,
              "speedup": median["plain"] / median["cached"], "max_parameter_gap": gap}
    write_result(args.out, "reps_step_cost", result, to_markdown(result))
    return result


if __name__ == "__main__":
    main()
