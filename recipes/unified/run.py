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
import shutil
import sys
from pathlib import Path

import hydra
import matplotlib
from omegaconf import DictConfig, OmegaConf

from torchrl_mirror.exact import (
    METHODS,
    CumulativeSchedule,
    FiniteMDP,
    StepSizeSchedule,
    optimality_trace,
)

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
    if not isinstance(cfg.n_iterations, int) or cfg.n_iterations < 1:
        raise ValueError(f"n_iterations must be an integer ≥ 1, got {cfg.n_iterations!r}")
    if not isinstance(cfg.target_gap, (int, float)) or not cfg.target_gap > 0:
        raise ValueError(f"target_gap must be a number > 0, got {cfg.target_gap!r}")


def make_schedule(section: str, cfg: DictConfig) -> StepSizeSchedule:
    try:
        return StepSizeSchedule(cfg.kind, float(cfg.step_size), float(cfg.ratio))
    except (TypeError, ValueError) as err:
        raise ValueError(f"{section}: {err}") from None


def describe(schedule) -> str:
    if isinstance(schedule, CumulativeSchedule):
        return f"Σ_(j≤k) of the MD steps ({describe(schedule.base)})"
    if schedule.kind == "geometric":
        return f"η_k = {schedule.step_size:g}·{schedule.ratio:g}^(k−1)"
    if schedule.kind == "linear":
        return f"η_k = {schedule.step_size:g}·k"
    return f"η_k = {schedule.step_size:g}"


def run(cfg: DictConfig, out_dir: Path) -> dict:
    check_config(cfg)
    md_schedule = make_schedule("schedule", cfg.schedule)
    if cfg.da_schedule.kind == "cumulative":
        da_schedule = CumulativeSchedule(md_schedule)
    else:
        da_schedule = make_schedule("da_schedule", cfg.da_schedule)
    mdps = {}
    for name in cfg.mdps:
        try:
            mdps[name] = BUILDERS[name](**cfg[name])
        except (TypeError, ValueError) as err:
            raise ValueError(f"{name}: {err}") from None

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
            dual = method in DUAL_AVERAGING  # drawn thin and dashed over their MD twins
            gaps = [max(g, 1e-16) for g in trace.gaps]
            ax.semilogy(range(len(gaps)), gaps, "--" if dual else "-", lw=1.2 if dual else 3,
                        alpha=1.0 if dual else 0.55, label=method)
        ax.axhline(cfg.target_gap, color="grey", lw=0.8, ls=":", label=f"target {cfg.target_gap:g}")
        X, A = mdps[name].n_states, mdps[name].n_actions
        ax.set(title=f"{name}: |X| = {X}, |A| = {A}", xlabel="iteration k",
               ylabel="optimality gap ρ* − ρ(π_k)")
        ax.legend(fontsize=8)
    fig.suptitle(
        f"mirror descent (solid): {describe(md_schedule)};  dual averaging (dashed): "
        f"{describe(da_schedule)}.  Gaps below 1e-16 are drawn at 1e-16.",
        fontsize=8,
    )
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
    except (ValueError, TypeError, RuntimeError) as err:
        # Nothing of this run is worth keeping: remove the folder Hydra made for it.
        if not any(p.suffix in {".png", ".md", ".json"} for p in out_dir.iterdir()):
            shutil.rmtree(out_dir, ignore_errors=True)
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
