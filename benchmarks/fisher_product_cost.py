"""Fisher-vector products two ways, on the TRPO recipe's policies: the Hessian of the mean
KL (the library's ``kl_hessian_vector_product``, a double backward) against the
distribution's closed-form Fisher (one Jacobian-vector and one vector-Jacobian product).

For a softmax policy with logits z_θ(x), the Fisher of the mean KL at θ_old is

    F v = (1/N) Σ_x J_xᵀ M_x J_x v,   J_x = ∂z_θ(x)/∂θ,   M_x = diag(p_x) − p_x p_xᵀ,

so F v needs J v (forward mode: ``torch.func.linearize``, which traces the network once
per step and reuses the trace for every product) and a vector-Jacobian product through
the logits' graph (one backward). This script checks that both give the same F v and
times them (setup once per trust-region step, then one product per conjugate-gradient
iteration), rounds interleaved, one torch thread:

    bash .ci/venv python benchmarks/fisher_product_cost.py
    bash .ci/venv python benchmarks/fisher_product_cost.py --rounds 3 --products 5

Writes benchmarks/results/fisher_product_cost.{json,md} with the commit it ran on.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from datetime import date
from pathlib import Path

import torch
from tensordict import TensorDict
from torch.func import functional_call, linearize
from torchrl.data import OneHot
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_mirror.models import make_actor
from torchrl_mirror.objectives import ConditionalDivergenceLoss
from torchrl_mirror.optim.fisher import flat_grad, kl_hessian_vector_product

sys.path.insert(0, str(Path(__file__).parent))
from protocol import recorded_command, write_result  # noqa: E402
from run import git_commit, machine  # noqa: E402

# (name, observation size, hidden layers, actions, rows the Fisher is averaged over)
CASES = [
    ("CartPole-v1 policy, 4,096-frame batch", 4, [64, 64], 2, 4096),
    ("Breakout policy (262,468 parameters), fisher_stride=10", 4096, [64], 4, 410),
    ("Breakout policy (262,468 parameters), fisher_stride=1", 4096, [64], 4, 4096),
]


def hessian_product(divergence: ConditionalDivergenceLoss, batch: TensorDict, params):
    """The library's path: v ↦ ∇²(mean KL) v by a double backward (no damping)."""
    return kl_hessian_vector_product(divergence.divergence(batch).mean(), params, 0.0)


def closed_form_product(actor, batch: TensorDict, params):
    """v ↦ (1/N) Σ_x J_xᵀ (diag p − p pᵀ) J_x v for the actor's softmax over logits."""
    net = actor.module[0].module  # the MLP that writes the logits
    names = [name for name, _ in net.named_parameters()]
    obs = batch["observation"]
    logits, jvp = linearize(lambda p: functional_call(net, p, (obs,)),
                            {n: p.detach() for n, p in zip(names, params, strict=True)})
    probs = torch.softmax(logits, -1)
    logits_with_graph = net(obs)
    sizes = [p.numel() for p in params]

    def product(v: torch.Tensor) -> torch.Tensor:
        pieces = torch.split(v, sizes)
        jv = jvp({n: piece.view_as(p) for n, piece, p in zip(names, pieces, params,
                                                              strict=True)})
        mjv = probs * jv - probs * (probs * jv).sum(-1, keepdim=True)
        return flat_grad((logits_with_graph * mjv).sum() / obs.shape[0], params,
                         retain_graph=True)

    return product


def tangent_product(actor, batch: TensorDict, params):
    """The same closed form with J v written out for the MLP (Linear layers and tanh):
    the tangent is pushed through the cached activations, so no forward pass is redone."""
    net = actor.module[0].module
    layers = list(net)
    if not all(isinstance(m, (torch.nn.Linear, torch.nn.Tanh)) for m in layers):
        raise ValueError("tangent_product serves MLPs of Linear and Tanh layers")
    obs = batch["observation"]
    inputs, h = [], obs
    with torch.no_grad():
        for m in layers:
            inputs.append(h)
            h = m(h)
    probs = torch.softmax(h, -1)
    logits_with_graph = net(obs)
    sizes = [p.numel() for p in params]

    def product(v: torch.Tensor) -> torch.Tensor:
        pieces = iter(torch.split(v, sizes))
        t = None
        for m, a in zip(layers, inputs, strict=True):
            if isinstance(m, torch.nn.Linear):  # parameters in order: weight, bias
                dw, db = next(pieces).view_as(m.weight), next(pieces)
                t = a @ dw.T + db + (0 if t is None else t @ m.weight.detach().T)
            else:
                y = torch.tanh(a)
                t = t * (1 - y * y)
        mjv = probs * t - probs * (probs * t).sum(-1, keepdim=True)
        return flat_grad((logits_with_graph * mjv).sum() / obs.shape[0], params,
                         retain_graph=True)

    return product


BUILDERS = {"hessian": lambda actor, div, batch, params: hessian_product(div, batch, params),
            "closed_form": lambda actor, div, batch, params: closed_form_product(
                actor, batch, params),
            "tangent": lambda actor, div, batch, params: tangent_product(actor, batch, params)}


def measure(name: str, obs_dim: int, hidden: list[int], n_actions: int, rows: int,
            rounds: int, products: int, seed: int = 0) -> dict:
    torch.manual_seed(seed)
    actor = make_actor(obs_dim, OneHot(n_actions), hidden=hidden)
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        batch = actor(TensorDict({"observation": torch.rand(rows, obs_dim)}, [rows]))
    divergence = ConditionalDivergenceLoss(actor)
    params = [p for p in actor.parameters() if p.requires_grad]
    v = torch.randn(sum(p.numel() for p in params))
    exact = hessian_product(divergence, batch, params)(v)
    gaps = {k: ((build(actor, divergence, batch, params)(v) - exact).norm()
                / exact.norm()).item() for k, build in BUILDERS.items() if k != "hessian"}
    times: dict[str, dict[str, list[float]]] = {k: {"setup_ms": [], "product_ms": []}
                                                for k in BUILDERS}
    for _ in range(rounds):
        for key, build in BUILDERS.items():
            start = time.perf_counter()
            fvp = build(actor, divergence, batch, params)
            times[key]["setup_ms"].append(1e3 * (time.perf_counter() - start))
            start = time.perf_counter()
            for _ in range(products):
                fvp(v)
            times[key]["product_ms"].append(1e3 * (time.perf_counter() - start) / products)
    med = {k: {m: statistics.median(x) for m, x in t.items()} for k, t in times.items()}
    per_step = {k: m["setup_ms"] + 11 * m["product_ms"] for k, m in med.items()}  # CG 10 + sFs
    return {"case": name, "parameters": sum(p.numel() for p in params), "rows": rows,
            "relative_gap": gaps, "median_ms": med, "samples_ms": times,
            "step_ms_with_11_products": per_step,
            "speedup_per_product": {k: med["hessian"]["product_ms"] / med[k]["product_ms"]
                                    for k in gaps},
            "speedup_per_step": {k: per_step["hessian"] / per_step[k] for k in gaps}}


def to_markdown(result: dict) -> str:
    lines = [f"Fisher-vector products, one torch thread, {result['date']}, commit "
             f"`{result['commit']}`, `{result['command']}`. Medians over "
             f"{result['rounds']} interleaved rounds of {result['products']} products; a step "
             "is one setup and 11 products (10 CG iterations and sᵀFs).", "",
             "Hessian: `kl_hessian_vector_product` (the library's); closed form: J v by "
             "`torch.func.linearize`; tangent: J v pushed by hand through the MLP's cached "
             "activations. Both closed forms take the VJP through the logits' graph.", "",
             "| policy, rows | parameters | way | ‖Fv − Hessian's‖ / ‖Hessian's‖ | setup ms "
             "| product ms | speed-up over the Hessian, per product / per step |",
             "|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        for way, m in r["median_ms"].items():
            gap = f"{r['relative_gap'][way]:.1e}" if way in r["relative_gap"] else "—"
            speed = (f"{r['speedup_per_product'][way]:.2f}× / {r['speedup_per_step'][way]:.2f}×"
                     if way in r["speedup_per_product"] else "1")
            lines.append(f"| {r['case']}, {r['rows']:,} | {r['parameters']:,} | {way} | {gap} "
                         f"| {m['setup_ms']:.2f} | {m['product_ms']:.3f} | {speed} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--products", type=int, default=20)
    parser.add_argument("--cases", type=int, nargs="+", default=list(range(len(CASES))),
                        help="indices into CASES")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.products < 1:
        parser.error("--rounds and --products must be ≥ 1")
    torch.set_num_threads(1)
    rows = [measure(*CASES[i], rounds=args.rounds, products=args.products)
            for i in args.cases]
    result = {"date": date.today().isoformat(), "commit": git_commit(), "machine": machine(),
              "torch": torch.__version__, "rounds": args.rounds, "products": args.products,
              "command": recorded_command("fisher_product_cost.py",
                                          sys.argv[1:] if argv is None else argv),
              "rows": rows}
    write_result(args.out, "fisher_product_cost", result, to_markdown(result))
    return result


if __name__ == "__main__":
    main()
