"""Cost of one trust-region step on the report's Atari policy, as a multiple of one
forward+backward of the surrogate (issue 4's target: at most 15).

    bash .ci/venv python benchmarks/trust_region_cost.py
    bash .ci/venv python benchmarks/trust_region_cost.py --batch 2000 --repeats 2

The policy is the report's (§4.2.3): flattened 64×64 grayscale frames → 64 units (tanh)
→ softmax over 4 actions, 262,468 parameters. Each timing is the median of
``--repeats``; the batch's observations are random pixels in [0, 1]. Writes
benchmarks/results/trust_region_cost.{json,md}. One torch thread unless ``--threads``.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from datetime import date
from pathlib import Path

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import ProbabilisticActor

from torchrl_mirror.objectives import ConditionalDivergenceLoss, SurrogateLoss
from torchrl_mirror.optim import MirrorDescent


def reports_policy(n_actions: int = 4) -> ProbabilisticActor:
    """The report's Atari policy: 64×64 grayscale pixels → 64 tanh units → logits."""
    net = torch.nn.Sequential(
        torch.nn.Linear(64 * 64, 64), torch.nn.Tanh(), torch.nn.Linear(64, n_actions)
    )
    return ProbabilisticActor(
        TensorDictModule(net, ["observation"], ["logits"]),
        in_keys=["logits"],
        distribution_class=torch.distributions.Categorical,
        return_log_prob=True,
    )


def median_time(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=10_000)
    parser.add_argument("--cg-iterations", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)

    actor = reports_policy()
    n_params = sum(p.numel() for p in actor.parameters())
    batch = TensorDict({"observation": torch.rand(args.batch, 64 * 64)}, [args.batch])
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        batch = actor(batch)
    batch["advantage"] = torch.randn(args.batch, 1)
    surrogate = SurrogateLoss(actor)
    md = MirrorDescent(
        surrogate, ConditionalDivergenceLoss(actor), mode="trust_region", max_kl=0.01,
        cg_iterations=args.cg_iterations, cg_residual_tol=0.0,
    )
    saved = {k: v.clone() for k, v in actor.state_dict().items()}

    def forward_backward():
        actor.zero_grad()
        surrogate(batch)["loss_surrogate"].backward()

    def trust_region_step():
        actor.load_state_dict(saved)  # every step starts from the same θ_old
        return md.step(batch)

    t_fb = median_time(forward_backward, args.repeats)
    t_tr = median_time(trust_region_step, args.repeats)
    info = trust_region_step()
    ratio = t_tr / t_fb
    result = {
        "date": str(date.today()),
        "machine": platform.processor() or platform.machine(),
        "torch": torch.__version__,
        "threads": args.threads,
        "parameters": n_params,
        "batch": args.batch,
        "cg_iterations": int(info["cg_iterations"]),
        "backtracks": int(info["backtracks"]),
        "forward_backward_s": t_fb,
        "trust_region_step_s": t_tr,
        "ratio": ratio,
    }
    table = (
        f"Trust-region step on the report's policy ({n_params:,} parameters), batch "
        f"{args.batch:,}, {args.threads} torch thread(s), median of {args.repeats}. "
        f"{result['date']}, {result['machine']}, torch {torch.__version__}.\n\n"
        "| forward+backward of the surrogate | one trust-region step "
        f"({result['cg_iterations']} CG iterations, {result['backtracks']} backtracks) "
        "| ratio (target ≤ 15) |\n|---|---|---|\n"
        f"| {t_fb * 1e3:.1f} ms | {t_tr * 1e3:.1f} ms | {ratio:.1f} |\n"
    )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "trust_region_cost.json").write_text(json.dumps(result, indent=1))
    (args.out / "trust_region_cost.md").write_text(table)
    print(table)


if __name__ == "__main__":
    main()
