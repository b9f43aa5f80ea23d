"""One recipe config over several seeds: how its runs end, in one table with its commit.

    bash .ci/venv python benchmarks/seed_sweep.py --recipe a3c --seeds 0-4 \\
        --out benchmarks/results/a3c_default_500k -- eval.interval_frames=50000
    bash .ci/venv python benchmarks/seed_sweep.py --recipe trpo --seeds 5-9 \\
        --config-name config_acrobot --out benchmarks/results/trpo_acrobot

Runs ``recipes/<recipe>/train.py -m seed=...`` (Hydra's basic launcher: one job at a
time, so frames/s are each run's alone; an A3C job starts its own workers), with the
overrides after ``--`` and ``logger.backend=none``, into a temporary sweep folder. Then
writes into ``--out``: ``runs.jsonl`` (per seed: frames, training frames/s, final and
best evaluation return, the frame of the first evaluation at or above the protocol's
threshold and the frame from which every later one stays there, the evaluation curve),
``table.md`` and ``meta.json`` (date, commit, command, machine). Reported, never
asserted: what "the default run ends ≥ 475 on 5 of 5 seeds" rests on.

``--protocol`` runs the suite's settings for the recipe (``benchmarks/run.py``: its
100,000-frame budget, evaluation every 5,000 frames over 10 episodes, one thread), so a
tuning round compares with the suite; an override after ``--`` with the same key wins.
Without it each config's own budget and interval apply (``config_pendulum``: 200,000
frames, every 10,000).

``--final-episodes N`` also scores each run's final policy (its last checkpoint, the
deterministic action) on N fresh episodes, env ``i`` seeded ``50000 + N·seed + i``, far
from the training and evaluation envs: the mean and its standard error. A 10-episode
evaluation of a Pendulum policy has a standard deviation near 30, so "stable at −200"
can fail on the last evaluation of a policy whose true mean is −150; the N-episode mean
is the quantity a tuning round can compare without that noise (recipes whose
checkpoint holds ``actor`` and ``config``: trpo, reps).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from omegaconf import OmegaConf  # noqa: E402
from protocol import THRESHOLDS, first_and_stable, recorded_command  # noqa: E402
from run import git_commit, machine  # noqa: E402


def parse_seeds(text: str) -> list[int]:
    """``"0-4"`` → [0, 1, 2, 3, 4]; ``"5,7"`` → [5, 7].

    Example:
        >>> parse_seeds("5-9"), parse_seeds("0,3")
        ([5, 6, 7, 8, 9], [0, 3])
    """
    try:
        if "-" in text:
            first, last = (int(x) for x in text.split("-"))
            seeds = list(range(first, last + 1))
        else:
            seeds = [int(x) for x in text.split(",")]
    except ValueError:
        raise SystemExit(f"--seeds: a range FIRST-LAST or a comma list, got {text!r}") from None
    if not seeds:
        raise SystemExit(f"--seeds: no seed in {text!r}")
    return seeds


def seed_record(seed: int, summary: dict) -> dict:
    """One runs.jsonl line from a run's summary.json."""
    threshold = THRESHOLDS.get(summary["env"])
    first, stable = (first_and_stable(summary["eval_curve"], threshold)
                     if threshold is not None else (None, None))
    return {"seed": seed, "env": summary["env"], "algorithm": summary["algorithm"],
            "frames": summary["frames"], "fps": summary["fps"],
            "final_eval_return": summary["final_eval_return"],
            "best_eval_return": summary["best_eval_return"], "threshold": threshold,
            "first_at_threshold": first, "stable_from": stable,
            "eval_curve": summary["eval_curve"]}


def protocol_overrides(recipe: str, overrides: list[str]) -> list[str]:
    """The suite's Hydra overrides for ``recipe`` (``benchmarks/run.py``), then
    ``overrides``; a key in both keeps the value ``overrides`` gives.

    Example:
        >>> protocol_overrides("trpo", ["eval.interval_frames=2000", "optim.max_kl=0.02"])[:3]
        ['collector.total_frames=100000', 'eval.episodes=10', 'threads=1']
    """
    from protocol import EVAL_EPISODES, EVAL_INTERVAL
    from run import FRAMES, OURS

    spec = next((r for r in OURS.values() if r.script == f"recipes/{recipe}/train.py"), None)
    if spec is None:
        raise SystemExit(f"--protocol: the suite runs no {recipe!r} recipe")
    suite = [f"{spec.budget_key}={FRAMES}",
             *(c.format(interval=EVAL_INTERVAL, episodes=EVAL_EPISODES) for c in spec.common)]
    given = {o.split("=", 1)[0].lstrip("+~") for o in overrides}
    return [o for o in suite if o.split("=", 1)[0] not in given | {"logger.backend"}
            ] + list(overrides)


FINAL_SEED_OFFSET = 50000
"""Where the final-policy episodes' seeds start (``--final-episodes``)."""


def load_final_actor(run_dir: Path):
    """The actor of ``run_dir``'s last checkpoint and the run's config (recipes whose
    checkpoint holds ``actor`` and ``config``: trpo, reps)."""
    import torch

    from torchrl_mirror.envs import make_env
    from torchrl_mirror.training.checks import configured_actor, env_options

    checkpoints = sorted((run_dir / "checkpoints").glob("*.pt"))
    if not checkpoints:
        raise SystemExit(f"--final-episodes: no checkpoint in {run_dir / 'checkpoints'}")
    state = torch.load(checkpoints[-1], map_location="cpu", weights_only=False)
    if "actor" not in state or "config" not in state:
        raise SystemExit(f"--final-episodes: {checkpoints[-1].name} has no actor and config "
                         "(the trpo and reps recipes' checkpoints have them)")
    cfg = OmegaConf.create(state["config"])
    env = make_env(cfg.env.id, 1, seed=0, **env_options(cfg))
    actor = configured_actor(cfg, env.observation_spec["observation"].shape[-1],
                             env.action_spec_unbatched)
    env.close()
    actor.load_state_dict(state["actor"])
    return actor, cfg


def final_policy_return(run_dir: Path, episodes: int, seed: int) -> tuple[float, float]:
    """The mean return of ``run_dir``'s last checkpointed policy over ``episodes`` fresh
    episodes (its deterministic action, the config's evaluation step cap), env ``i``
    seeded ``FINAL_SEED_OFFSET + episodes · seed + i``; and the mean's standard error."""
    from torchrl_mirror.envs import make_env
    from torchrl_mirror.training.checks import env_options
    from torchrl_mirror.training.evaluation import episode_returns

    actor, cfg = load_final_actor(run_dir)
    env = make_env(cfg.env.id, episodes, seed=FINAL_SEED_OFFSET + episodes * seed,
                   **env_options(cfg))
    returns = episode_returns(actor, env, cfg.eval.max_steps, "mode")
    env.close()
    sem = returns.std().item() / episodes ** 0.5 if episodes > 1 else float("nan")
    return returns.mean().item(), sem


def table(records: list[dict]) -> str:
    """The markdown table of ``records`` and a line of medians."""
    def frame(x):
        return "never" if x is None else f"{x:,}"

    scored = "final_policy_return" in records[0]
    lines = ["| seed | final eval return | best | first ≥ threshold | stable from | frames/s |"
             + (" final policy, N episodes (± s.e.) |" if scored else ""),
             "|---|---|---|---|---|---|" + ("---|" if scored else "")]
    for r in records:
        lines.append(f"| {r['seed']} | {r['final_eval_return']:.1f} | "
                     f"{r['best_eval_return']:.1f} | {frame(r['first_at_threshold'])} | "
                     f"{frame(r['stable_from'])} | {r['fps']:,.0f} |"
                     + (f" {r['final_policy_return']:.1f} ± {r['final_policy_sem']:.1f} |"
                        if scored else ""))
    threshold = records[0]["threshold"]
    if threshold is not None:
        ended = sum(r["final_eval_return"] >= threshold for r in records)
        final = statistics.median(r["final_eval_return"] for r in records)
        fps = statistics.median(r["fps"] for r in records)
        lines.append(f"\nFinal evaluation ≥ {threshold:g} on {ended} of {len(records)} seeds; "
                     f"median final {final:.1f}, median frames/s {fps:,.0f}.")
    if scored:
        values = [r["final_policy_return"] for r in records]
        lines.append(f"Final policy over {records[0]['final_policy_episodes']} episodes: "
                     f"median {statistics.median(values):.1f}, worst {min(values):.1f}.")
    return "\n".join(lines) + "\n"


def run_sweep(recipe: str, seeds: list[int], config_name: str | None, overrides: list[str],
              sweep: Path) -> None:
    """The recipe's Hydra multirun over ``seeds`` into ``sweep`` (one job at a time)."""
    cmd = [sys.executable, str(ROOT / "recipes" / recipe / "train.py"),
           *(["--config-name", config_name] if config_name else []),
           "-m", f"hydra.sweep.dir={sweep}", "hydra.sweep.subdir=${seed}",
           "hydra/launcher=basic", f"seed={','.join(map(str, seeds))}",
           "logger.backend=none", *overrides]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, cwd=ROOT, env=env)
    if proc.returncode:
        raise SystemExit(f"the sweep failed (status {proc.returncode}); nothing written")


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    split = argv.index("--") if "--" in argv else len(argv)
    ours, overrides = argv[:split], argv[split + 1:]
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--recipe", required=True, choices=sorted(
        d.name for d in (ROOT / "recipes").iterdir() if (d / "train.py").exists()))
    p.add_argument("--config-name", default=None, help="the recipe's config (config.yaml)")
    p.add_argument("--seeds", default="0-4", help="FIRST-LAST or a comma list")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--from-sweep", type=Path, default=None,
                   help="tabulate a finished sweep folder (subfolders named by seed) "
                        "instead of running one; needs --commit")
    p.add_argument("--commit", default=None, help="with --from-sweep: the commit it ran")
    p.add_argument("--protocol", action="store_true",
                   help="the suite's budget and evaluation (benchmarks/run.py) for the recipe")
    p.add_argument("--final-episodes", type=int, default=0,
                   help="score each run's final policy on this many fresh episodes (0: no)")
    args = p.parse_args(ours)
    seeds = parse_seeds(args.seeds)
    if args.final_episodes < 0:
        raise SystemExit(f"--final-episodes: must be ≥ 0, got {args.final_episodes}")
    if args.from_sweep is not None and not args.commit:
        raise SystemExit("--from-sweep needs --commit (the commit the sweep ran on)")
    commit = args.commit or git_commit(args.out)
    with tempfile.TemporaryDirectory() as tmp:
        sweep = args.from_sweep or Path(tmp)
        if args.from_sweep is None:
            run_sweep(args.recipe, seeds, args.config_name,
                      protocol_overrides(args.recipe, overrides) if args.protocol
                      else overrides, sweep)
        missing = [s for s in seeds if not (sweep / str(s) / "summary.json").exists()]
        if missing:
            raise SystemExit(f"no summary.json for seeds {missing} in the sweep; nothing written")
        records = [seed_record(s, json.loads((sweep / str(s) / "summary.json").read_text()))
                   for s in seeds]
        if args.final_episodes:
            for record in records:
                mean, sem = final_policy_return(sweep / str(record["seed"]),
                                                args.final_episodes, record["seed"])
                record |= {"final_policy_return": mean, "final_policy_sem": sem,
                           "final_policy_episodes": args.final_episodes}
    args.out.mkdir(parents=True, exist_ok=True)
    shown = [a for i, a in enumerate(argv) if not (a == "--from-sweep" or (
        i and argv[i - 1] == "--from-sweep"))]
    command = recorded_command("seed_sweep.py", shown)
    if args.from_sweep is not None:  # the recipe command that sweep ran, from Hydra's record
        task = OmegaConf.load(args.from_sweep / "multirun.yaml").hydra.overrides.task
        command += (f" (tabulating \"python recipes/{args.recipe}/train.py -m "
                    f"{' '.join(o for o in task if not o.startswith('hydra.'))}\")")
    meta = {"date": str(date.today()), "commit": commit, "command": command,
            "machine": machine()}
    (args.out / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    (args.out / "meta.json").write_text(json.dumps(meta, indent=1) + "\n")
    body = (f"{records[0]['algorithm']} on {records[0]['env']}, seeds {args.seeds}; "
            f"{meta['date']}, commit {commit}, `{command}`.\n\n" + table(records))
    (args.out / "table.md").write_text(body)
    print(body)


if __name__ == "__main__":
    main()
