"""The unified view, exactly: REPS, TRPO and A3C as mirror descent / dual averaging.

Runs the five exact methods (torchrl_mirror.exact.METHODS) from the uniform policy on a
Garnet and on RiverSwim, and writes to the Hydra run folder:

* ``optimality_gap.png``: ρ* − ρ(π_k) against k, log scale, one panel per MDP;
* ``iterations_to_target.md``: the first k with ρ* − ρ(π_k) ≤ target_gap;
* ``summary.json``: every trace.

    python recipes/unified/run.py
    python recipes/unified/run.py schedule.kind=geometric schedule.step_size=4 n_iterations=15
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import hydra
import matplotlib
from omegaconf import DictConfig, OmegaConf

from torchrl_mirror.exact import METHODS, FiniteMDP, StepSizeSchedule, optimality_trace

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DUAL_AVERAGING = {"da_conditional", "da_shannon"}
BUILDERS = {"garnet": FiniteMDP.garnet, "river_swim": FiniteMDP.river_swim}


def check_config(cfg: DictConfig) -> None:
    """Fail before any work with a message that names the bad setting."""
    for name in cfg.mdps:
        if name not in BUILDERS:
            raise ValueError(f"mdps: unknown MDP {name!r}; choose from {sorted(BUILDERS)}")
    for method in cfg.methods:
        if method not in METHODS:
            raise ValueError(f"methods: unknown method {method!r}; choose from {sorted(METHODS)}")
    if cfg.n_iterations < 1:
        raise ValueError(f"n_iterations must be ≥ 1, got {cfg.n_iterations}")
    if not cfg.target_gap > 0:
        raise ValueError(f"target_gap must be > 0, got {cfg.target_gap}")


def make_schedule(section: str, cfg: DictConfig) -> StepSizeSchedule:
    try:
        return StepSizeSchedule(cfg.kind, float(cfg.step_size), float(cfg.ratio))
    except ValueError as err:
        raise ValueError(f"{section}: {err}") from None


def run(cfg: DictConfig, out_dir: Path) -> dict:
    check_config(cfg)
    md_schedule = make_schedule("schedule", cfg.schedule)
    da_schedule = make_schedule("da_schedule", cfg.da_schedule)
    mdps = {name: BUILDERS[name](**cfg[name]) for name in cfg.mdps}

    # 1. every method on every MDP, from the uniform policy
    results = {}
    for name, mdp in mdps.items():
        rho_star = float(mdp.solve().rho)
        results[name] = {
            method: optimality_trace(
                mdp,
                method,
                da_schedule if method in DUAL_AVERAGING else md_schedule,
                cfg.n_iterations,
                rho_star=rho_star,
            )
            for method in cfg.methods
        }

    # 2. the optimality gap against k, log scale
    fig, axes = plt.subplots(1, len(mdps), figsize=(5.5 * len(mdps), 4), squeeze=False)
    for ax, (name, traces) in zip(axes[0], results.items(), strict=True):
        for method, trace in traces.items():
            style = "--" if method in DUAL_AVERAGING else "-"
            gaps = [max(g, 1e-16) for g in trace.gaps]
            ax.semilogy(range(len(gaps)), gaps, style, label=method)
        ax.axhline(cfg.target_gap, color="grey", lw=0.5)
        ax.set(title=f"{name} {tuple(mdps[name].P.shape[:2])}", xlabel="iteration k",
               ylabel="ρ* − ρ(π_k)")
        ax.legend(fontsize=8)
    fig.suptitle(f"MD schedule: {md_schedule}; DA schedule: {da_schedule}", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "optimality_gap.png", dpi=120)
    plt.close(fig)

    # 3. iterations to reach the target gap
    lines = [
        f"Iterations k to reach ρ* − ρ(π_k) ≤ {cfg.target_gap:g} (of {cfg.n_iterations})",
        "",
        "| method | " + " | ".join(results) + " |",
        "|---" * (len(results) + 1) + "|",
    ]
    for method in cfg.methods:
        cells = []
        for traces in results.values():
            k = traces[method].iterations_to(cfg.target_gap)
            cells.append(str(k) if k is not None else f"> {cfg.n_iterations}")
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    table = "\n".join(lines) + "\n"
    (out_dir / "iterations_to_target.md").write_text(table)

    summary = {
        "config": OmegaConf.to_container(cfg, resolve=True),
        "results": {
            name: {m: t.__dict__ for m, t in traces.items()} for name, traces in results.items()
        },
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1))
    print(table)
    print(f"wrote {out_dir / 'optimality_gap.png'}, iterations_to_target.md, summary.json")
    return summary


@hydra.main(config_path=".", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    out_dir = Path(hydra.core.hydra_config.HydraConfig.get().runtime.output_dir)
    try:
        run(cfg, out_dir)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
