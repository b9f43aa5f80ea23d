"""The report's experiment: does the direction of TRPO's KL bound change what the agent learns?

Runs recipes/trpo/train.py as one Hydra multirun over loss.kl_direction=forward
(KL(π_old‖π), the TRPO paper) and =reverse (KL(π‖π_old), the unified view) and several
seeds, on the recipe's launcher (joblib, one job per core), then plots, for each
direction, the evaluation return, the policy's mean entropy and the share of each action
over training (the report saw the forward direction collapse toward moving left on
Breakout), and compares the directions with statistics over the seeds:

- per run: the final policy's mean *sampled* return over ``--final-episodes`` (32)
  episodes (``recipes/evaluate.py`` on its last checkpoint, episodes seeded 20000 + i),
  its final mean entropy, and the share of each action over the last 10% of its frames;
- between the directions, for each of those: the difference of the means, reverse −
  forward, with a bootstrap 95% interval (scipy.stats.bootstrap, percentile, seeds
  resampled within each direction) and a two-sided permutation-test p-value
  (scipy.stats.permutation_test, direction labels permuted between seeds); and, since the
  two runs of a seed start from the same networks and env seeds, a paired permutation
  test too (the two directions swapped within each seed's pair, exact over all 2ⁿ swaps
  for n ≤ 13 pairs), over the seeds that have both runs.

Writes kl_direction.png, kl_direction.json and kl_direction.md (the comparison table) to
--out. ``--recipe mdpo`` runs recipes/mdpo/train.py instead (its ``loss.kl_direction``
enters the proximal step to first order; TRPO's only through the line search).

    python recipes/trpo/kl_direction.py --seeds 0 1 2 --out outputs/kl_direction/cartpole \\
        -- collector.total_frames=50000
    python recipes/trpo/kl_direction.py --config-name config_atari --seeds 0 \\
        --out outputs/kl_direction/breakout
    python recipes/trpo/kl_direction.py --config-name config_minatar --seeds 0 1 2 3 4 5 6 7 8 9 \
        --out outputs/kl_direction/minatar_trpo -- checkpoint.interval=0
    python recipes/trpo/kl_direction.py --recipe mdpo --config-name config_minatar \
        --seeds 0 1 2 3 4 --out outputs/kl_direction/minatar_mdpo -- checkpoint.interval=0
    python recipes/trpo/kl_direction.py --plot-only RUN_DIR [RUN_DIR ...] --out DIR
    python recipes/trpo/kl_direction.py --config-name config_atari --seeds 5 \\
        --pool-with benchmarks/results/kl_direction_breakout_seeds0_4/kl_direction.json \\
        --out DIR -- env=breakout   # those runs' gymnasium backend: two are not pooled

``--pool-with`` adds the runs of earlier analyses (their ``kl_direction.json``) to the
comparison, so seeds trained in different sessions are tested together; the plot shows
only the run folders at hand.

Arguments after ``--`` are passed to every training run as overrides.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from collections import Counter
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TRAIN = Path(__file__).with_name("train.py")
RECIPES = {"trpo": TRAIN, "mdpo": TRAIN.parents[1] / "mdpo" / "train.py"}
EVALUATE = TRAIN.parents[1] / "evaluate.py"
LATE_FRACTION = 0.1  # action shares over the last 10% of a run's frames
DIRECTIONS = ("forward", "reverse")
COLORS = {"forward": "tab:blue", "reverse": "tab:orange"}


def run_all(config: str, seeds: list[int], out: Path, overrides: list[str],
            train: Path = TRAIN) -> list[Path]:
    """One Hydra multirun of train.py over directions × seeds, on the recipe's launcher
    (joblib: one job per core; pass ``hydra/launcher=ray`` after ``--`` for a Ray
    cluster). Job folders are ``out/<direction>_seed<seed>``. The jobs run side by side,
    so each one's update keeps the collection's thread count (``update_threads=null``,
    before ``overrides``, which can set it: config_atari's own is 0, every core)."""
    cmd = [sys.executable, str(train), "--config-name", config, "--multirun",
           f"hydra.sweep.dir={out}", "hydra.sweep.subdir=${loss.kl_direction}_seed${seed}",
           f"loss.kl_direction={','.join(DIRECTIONS)}",
           f"seed={','.join(str(seed) for seed in seeds)}", "update_threads=null",
           *overrides]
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
            "code_version": state.get("code_version"),  # the commit that wrote it
            "unfinished": f"from {latest.name}",
        }
    direction = "reverse" if "reverse" in summary["algorithm"] else "forward"
    config = run_dir / "config.yaml"
    policy = "mode"  # the recipes' default evaluation: the deterministic policy
    backend = None  # env.backend, where the recipe has one (Atari: gymnasium, ale_vector)
    if config.exists():
        from omegaconf import OmegaConf

        settings = OmegaConf.load(config)
        policy = settings.get("eval", {}).get("policy", "mode")
        backend = settings.get("env", {}).get("backend")
    return {"dir": str(run_dir), "direction": direction, "eval_policy": policy,
            "backend": backend, **summary}


def git_commit() -> str:
    """The commit the runs train on: ``torchrl_mirror.training.code_version`` (HEAD, with
    ``-dirty`` when tracked files differ from it)."""
    from torchrl_mirror.training import code_version

    return code_version()


def final_sampled_return(run_dir: Path, episodes: int) -> float | None:
    """The mean return of the run's last checkpoint's *sampled* policy over ``episodes``
    episodes (recipes/evaluate.py, seeded 20000 + i); ``None`` without a checkpoint."""
    import importlib.util

    checkpoints = sorted((run_dir / "checkpoints").glob("*.pt"))
    if not checkpoints:
        return None
    spec = importlib.util.spec_from_file_location("recipes_evaluate", EVALUATE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.evaluate(str(checkpoints[-1]), episodes, "sample", 20_000, None)["mean"]


def late_action_shares(behaviour: list[dict], fraction: float = LATE_FRACTION):
    """The mean share of each action over the iterations in the last ``fraction`` of the
    run's frames (``None`` for continuous actions)."""
    if not behaviour or behaviour[-1].get("action_shares") is None:
        return None
    last = behaviour[-1]["frames"]
    rows = [b["action_shares"] for b in behaviour if b["frames"] > (1 - fraction) * last]
    return [sum(column) / len(rows) for column in zip(*rows, strict=True)]


def compare(forward: list[float], reverse: list[float], resamples: int = 10_000,
            seed: int = 0) -> dict:
    """reverse − forward of the means, its bootstrap 95% interval (percentile) and a
    two-sided permutation-test p-value (exact when the labellings are few).

    Example:
        >>> c = compare([0.0, 0.1, 0.2, 0.1], [1.0, 1.1, 0.9, 1.2])
        >>> round(c["difference"], 3), c["p_value"] < 0.05
        (0.95, True)
    """
    import numpy as np
    from scipy import stats

    def difference(r, f, axis=-1):
        return np.mean(r, axis=axis) - np.mean(f, axis=axis)

    r, f = np.asarray(reverse, dtype=float), np.asarray(forward, dtype=float)
    out = {"difference": float(difference(r, f)), "n_reverse": len(r), "n_forward": len(f),
           "ci95": [float("nan"), float("nan")], "p_value": float("nan")}
    if len(r) < 2 or len(f) < 2:
        return out
    boot = stats.bootstrap((r, f), difference, n_resamples=resamples, method="percentile",
                           vectorized=True, random_state=seed)
    perm = stats.permutation_test((r, f), difference, permutation_type="independent",
                                  n_resamples=resamples, alternative="two-sided",
                                  vectorized=True, random_state=seed)
    out["ci95"] = [float(boot.confidence_interval.low), float(boot.confidence_interval.high)]
    out["p_value"] = float(perm.pvalue)
    return out


def compare_paired(pairs: list[tuple[float, float]], resamples: int = 10_000,
                   seed: int = 0) -> dict:
    """A two-sided paired permutation test of reverse − forward over ``pairs`` of
    (forward, reverse) values, one pair per seed: each pair's two values swapped or not,
    exact over all 2ⁿ swaps when 2ⁿ ≤ ``resamples``. With n pairs the smallest p it can
    give is 2 / 2ⁿ (0.125 for 4).

    Example:
        >>> c = compare_paired([(0.0, 1.0), (0.1, 1.2), (0.2, 1.1), (0.1, 0.9), (0.3, 1.3)])
        >>> c["n_pairs"], c["paired_p_value"]
        (5, 0.0625)
    """
    import numpy as np
    from scipy import stats

    out = {"n_pairs": len(pairs), "paired_p_value": float("nan")}
    if len(pairs) < 2:
        return out
    f, r = (np.asarray(column, dtype=float) for column in zip(*pairs, strict=True))

    def difference(r, f, axis=-1):
        return np.mean(r - f, axis=axis)

    perm = stats.permutation_test((r, f), difference, permutation_type="samples",
                                  n_resamples=resamples, alternative="two-sided",
                                  vectorized=True, random_state=seed)
    out["paired_p_value"] = float(perm.pvalue)
    return out


def run_key(record: dict) -> tuple[str, str]:
    """(direction, "seed S") from a run's folder name ``<direction>_seed<S>[_suffix]``
    (the folder's name where it has no seed)."""
    name = Path(record["dir"]).name
    match = re.search(r"_seed(\d+)", name)
    return record["direction"], (f"seed {match.group(1)}" if match else name)


def quantities(per_run: list[dict], action_names: list[str] | None) -> dict:
    """label → the value a per-run record gives (``None`` where it has none): the final
    sampled return, the final entropy and the late share of each action."""
    table = {"final sampled return": lambda r: r.get("final_sampled_return"),
             "final policy entropy (nats)": lambda r: r.get("final_policy_entropy")}
    shares = next((r["late_action_shares"] for r in per_run if r.get("late_action_shares")),
                  None)
    for i in range(len(shares or [])):
        name = action_names[i] if action_names and i < len(action_names) else f"action {i}"
        table[f"share of {name}, last 10% of frames"] = (
            lambda r, i=i: r["late_action_shares"][i] if r.get("late_action_shares") else None)
    return table


def comparison_table(per_run: list[dict], action_names: list[str] | None) -> dict:
    """Every compared quantity: each direction's values, the reverse − forward test, and
    the paired test over the seeds that have both directions."""
    table = {}
    for label, value in quantities(per_run, action_names).items():
        values = {d: [value(r) for r in per_run if r["direction"] == d and value(r) is not None]
                  for d in DIRECTIONS}
        keyed = [(run_key(r), value(r)) for r in per_run if "dir" in r and value(r) is not None]
        counts = Counter(k for k, _ in keyed)
        by_run = {k: v for k, v in keyed if counts[k] == 1}  # a seed's run twice: unpaired
        pairs = [(v, by_run[("reverse", seed)]) for (direction, seed), v in by_run.items()
                 if direction == "forward" and ("reverse", seed) in by_run]
        table[label] = {**values, **compare(values["forward"], values["reverse"]),
                        **compare_paired(pairs)}
    return table


def planned_settings(train: Path, config: str, overrides: list[str]) -> dict:
    """``{"env": <id>, "backend": <env.backend or None>}`` of the training runs: the
    recipe's config composed by Hydra with the overrides, as train.py composes it (both
    ``None`` if it does not compose here; the training then reports why)."""
    from hydra import compose, initialize_config_dir

    try:
        with initialize_config_dir(str(train.resolve().parent), version_base=None):
            env = compose(config, overrides=overrides).env
            return {"env": str(env.id), "backend": env.get("backend")}
    except Exception:  # noqa: BLE001 - any failure is train.py's to report
        return {"env": None, "backend": None}


def planned_env(train: Path, config: str, overrides: list[str]) -> str | None:
    """The env id the training runs will use (:func:`planned_settings`)."""
    return planned_settings(train, config, overrides)["env"]


def pooled_runs(results: list[Path], current: list[dict], final_episodes: int) -> list[dict]:
    """The ``per_run`` records of earlier analyses, each marked with the file it came from
    (a record that a file itself pooled keeps its first ``pooled_from``).

    Raises ``ValueError`` when a record's direction and seed (from its folder name,
    ``<direction>_seed<seed>[_suffix]``) are already among ``current`` or in another pooled
    file (one seed counted twice), when a file scored its final policies on a different
    number of episodes, or when a record's env (or, for files from before records named
    it, its number of actions) or its ``env.backend`` (where both name one: records from
    before 2026-12-22 do not) differs from the current runs'."""

    def actions(record: dict) -> int | None:
        shares = record.get("late_action_shares")
        return len(shares) if shares else None

    envs = {r["env"] for r in current if r.get("env")}
    backends = {r["backend"] for r in current if r.get("backend")}
    action_counts = {actions(r) for r in current if actions(r)}

    seen = {run_key(r): "the runs of this analysis" for r in current}
    pooled = []
    for path in results:
        result = json.loads(Path(path).read_text())
        if result.get("final_episodes") != final_episodes:
            raise ValueError(f"--pool-with {path}: its final policies were scored on "
                             f"{result.get('final_episodes')} episodes, this analysis on "
                             f"{final_episodes} (--final-episodes)")
        for record in result["per_run"]:
            if envs and record.get("env") and record["env"] not in envs:
                raise ValueError(f"--pool-with {path}: run {record['dir']} is on "
                                 f"{record['env']}, this analysis on {', '.join(envs)}")
            if backends and record.get("backend") and record["backend"] not in backends:
                raise ValueError(f"--pool-with {path}: run {record['dir']} trained on "
                                 f"env.backend={record['backend']}, this analysis's runs on "
                                 f"{', '.join(sorted(backends))} (their frames differ)")
            if action_counts and actions(record) and actions(record) not in action_counts:
                raise ValueError(f"--pool-with {path}: run {record['dir']} has "
                                 f"{actions(record)} actions, this analysis's runs "
                                 f"{', '.join(map(str, action_counts))}")
            run = run_key(record)
            if run in seen:
                raise ValueError(f"--pool-with {path}: the {run[0]} run of {run[1]} is "
                                 f"also in {seen[run]}")
            seen[run] = str(path)
            pooled.append({"pooled_from": str(path), **record})  # keeps an earlier source
    return pooled


def to_markdown(table: dict) -> str:
    """The comparison as a markdown table: per direction mean ± standard error (n), and
    reverse − forward with its interval and p-value."""
    import numpy as np

    def summary(values: list[float]) -> str:
        if not values:
            return "—"
        v = np.asarray(values, dtype=float)
        se = v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else float("nan")
        return f"{v.mean():.3g} ± {se:.2g} ({len(v)})"

    lines = ["| quantity | forward (mean ± s.e., n) | reverse | reverse − forward | "
             "bootstrap 95% interval | permutation p | paired p (pairs) |",
             "|---|---|---|---|---|---|---|"]
    for label, row in table.items():
        low, high = row["ci95"]
        paired = (f"{row['paired_p_value']:.3g} ({row['n_pairs']})"
                  if row.get("n_pairs", 0) >= 2 else "—")
        lines.append(f"| {label} | {summary(row['forward'])} | {summary(row['reverse'])} | "
                     f"{row['difference']:+.3g} | [{low:+.3g}, {high:+.3g}] | "
                     f"{row['p_value']:.3g} | {paired} |")
    return "\n".join(lines) + "\n"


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
    algorithm = runs[0].get("algorithm", "trpo").split()[0].upper() if runs else "TRPO"
    fig.suptitle(f"{algorithm} on {env}: KL(π_old‖π) (forward) against KL(π‖π_old) "
                 "(reverse)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    argv = sys.argv[1:]
    overrides = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[: argv.index("--")] if "--" in argv else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recipe", choices=sorted(RECIPES), default="trpo")
    parser.add_argument("--config-name", default="config")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--plot-only", type=Path, nargs="+", default=None,
                        help="plot and compare finished run folders instead of training")
    parser.add_argument("--action-names", nargs="+", default=None,
                        help="e.g. NOOP FIRE RIGHT LEFT for Breakout")
    parser.add_argument("--final-episodes", type=int, default=32,
                        help="sampled episodes of each run's final policy (0: skip)")
    parser.add_argument("--pool-with", type=Path, nargs="+", default=[],
                        help="earlier kl_direction.json files whose runs join the comparison")
    args = parser.parse_args(argv)
    for path in args.pool_with:  # before any training: a typo costs nothing
        if not path.is_file():
            parser.error(f"--pool-with {path}: no such file")
    settings = ({"env": None, "backend": None} if args.plot_only or not args.pool_with
                else planned_settings(RECIPES[args.recipe], args.config_name, overrides))
    planned = [] if args.plot_only else [  # the runs this invocation will train
        {"dir": f"{d}_seed{seed}", "direction": d, **settings}
        for d in DIRECTIONS for seed in args.seeds]
    try:
        pooled_runs(args.pool_with, planned, args.final_episodes)
    except ValueError as error:
        parser.error(str(error))
    args.out.mkdir(parents=True, exist_ok=True)
    commit = git_commit()  # before the runs: the code they ran
    run_dirs = args.plot_only or run_all(args.config_name, args.seeds, args.out, overrides,
                                         RECIPES[args.recipe])
    runs = [load(d) for d in run_dirs]
    plot(runs, args.out / "kl_direction.png", args.action_names)
    per_run = [{"dir": r["dir"], "direction": r["direction"], "env": r.get("env"),
                "frames": r["frames"],
                "code_version": r.get("code_version"),  # the commit that trained it
                "backend": r.get("backend"),  # env.backend: runs on two are not pooled
                "final_eval_return": r["final_eval_return"],
                "final_sampled_return": (final_sampled_return(Path(r["dir"]),
                                                              args.final_episodes)
                                         if args.final_episodes > 0 else None),
                "final_policy_entropy": r["behaviour"][-1]["policy_entropy"],
                "late_action_shares": late_action_shares(r["behaviour"])} for r in runs]
    try:
        per_run += pooled_runs(args.pool_with, per_run, args.final_episodes)
    except ValueError as error:
        parser.error(str(error))
    table = {
        d: {
            "final_eval_return": [r["final_eval_return"] for r in runs if r["direction"] == d],
            "best_eval_return": [r["best_eval_return"] for r in runs if r["direction"] == d],
            "final_policy_entropy": [r["behaviour"][-1]["policy_entropy"]
                                     for r in runs if r["direction"] == d],
        }  # the run folders at hand; per_run and the comparison add the pooled runs
        for d in DIRECTIONS
    }
    comparison = comparison_table(per_run, args.action_names)
    (args.out / "kl_direction.json").write_text(json.dumps(
        {"command": " ".join(["python recipes/trpo/kl_direction.py", *sys.argv[1:]]),
         ("analysed_at_commit" if args.plot_only else "commit"): commit,
         "runs": [r["dir"] for r in runs], "pooled_with": [str(p) for p in args.pool_with],
         "by_direction": table, "per_run": per_run,
         "comparison": comparison,
         "final_episodes": args.final_episodes, "late_fraction": LATE_FRACTION}, indent=1))
    (args.out / "kl_direction.md").write_text(to_markdown(comparison))
    print(to_markdown(comparison))
    print(f"wrote {args.out / 'kl_direction.png'}")


if __name__ == "__main__":
    main()
