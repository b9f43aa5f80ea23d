"""How far each iteration moves the policy: MDPO's penalty against PPO's clip, same settings.

    bash .ci/venv python benchmarks/step_size_trace.py --env Acrobot-v1 --seeds 0-4 \\
        --out benchmarks/results/mdpo_vs_ppo_step_sizes
    bash .ci/venv python benchmarks/step_size_trace.py --env Acrobot-v1 --seeds 0-4 \\
        --override optim.lr=0.002 --out benchmarks/results/mdpo_vs_ppo_step_sizes_lr2

For each seed, runs ``recipes/mdpo/train.py`` on the env's group (both KL directions
with ``--directions reverse,forward``) and ``benchmarks/peers/torchrl_ppo.py`` (TorchRL's
``ClipPPOLoss`` on the same config), one run at a time, and reads how far each iteration
moved the policy:

- MDPO: ``summary.json``'s ``behaviour``, per iteration the exact KL between the policy
  after the update and π_k over the batch's states, in the run's direction, and the
  penalty 1/t_k;
- PPO: the result file's ``behaviour``, per iteration the mean over the last epoch's
  minibatches of ``ClipPPOLoss``'s ``kl_approx`` (the sample estimate of KL(π_k‖π_θ)
  before each step) and ``clip_fraction``;
- both: the updated policy's mean entropy on the batch's states.

The two KLs agree to second order (``docs/mdpo.md``, "The direction"). Writes
``runs.jsonl`` (per run: the per-iteration trace and the evaluation curve), ``table.md``
(medians over seeds of the mean KL in each third of the run, the last iteration's, and
when each run is stable at the protocol's threshold) and ``meta.json`` (date, commit,
command, machine). Reported, never asserted.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
from datetime import date
from itertools import pairwise
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(Path(__file__).parent), str(Path(__file__).parent / "peers")]
from protocol import THRESHOLDS, first_and_stable, recorded_command  # noqa: E402
from run import git_commit, machine  # noqa: E402
from seed_sweep import parse_seeds  # noqa: E402
from torchrl_ppo import GROUPS  # noqa: E402  (the env groups the peer runs, so ours too)

THREADS = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def run_quietly(cmd: list[str], what: str) -> None:
    """Run ``cmd`` with one torch thread; on failure exit with its last line of error
    output (a bad ``--override`` is named by the recipe's or the peer's own message)."""
    proc = subprocess.run(cmd, cwd=ROOT, env=THREADS, capture_output=True, text=True)
    if proc.returncode:
        lines = (proc.stderr or proc.stdout).strip().splitlines() or ["no output"]
        raise SystemExit(f"{what} failed (status {proc.returncode}): {lines[-1]}")


def run_mdpo(env_id: str, seed: int, direction: str, frames: int, overrides: list[str],
             folder: Path) -> dict:
    """One recipe run; its trace (frames, KL, penalty, entropy) and evaluation curve."""
    cmd = [sys.executable, str(ROOT / "recipes" / "mdpo" / "train.py"), f"env={GROUPS[env_id]}",
           *overrides, f"seed={seed}", f"loss.kl_direction={direction}",
           f"collector.total_frames={frames}", "logger.backend=none", "checkpoint.interval=0",
           f"hydra.run.dir={folder}"]
    run_quietly(cmd, f"MDPO ({direction}, seed {seed})")
    summary = json.loads((folder / "summary.json").read_text())
    trace = [{"frames": b["frames"], "kl": b["kl"], "penalty": b["penalty"],
              "entropy": b["policy_entropy"]} for b in summary["behaviour"]]
    return {"library": f"mdpo-{direction}", "seed": seed, "env": env_id, "trace": trace,
            "eval_curve": summary["eval_curve"], "fps": summary["fps"], "overrides": overrides}


def run_ppo(env_id: str, seed: int, frames: int, overrides: list[str], out: Path) -> dict:
    """One run of the TorchRL PPO peer; its trace (frames, KL, clip fraction, entropy) and
    evaluation curve."""
    cmd = [sys.executable, str(ROOT / "benchmarks" / "peers" / "torchrl_ppo.py"), "--env",
           env_id, "--seed", str(seed), "--frames", str(frames), "--out", str(out),
           *(f"--override={o}" for o in overrides)]
    run_quietly(cmd, f"the TorchRL PPO peer (seed {seed})")
    result = json.loads(out.read_text())
    trace = [{"frames": b["frames"], "kl": b["kl_approx"], "clip_fraction": b["clip_fraction"],
              "entropy": b["policy_entropy"]} for b in result["behaviour"]]
    return {"library": "torchrl-ppo", "seed": seed, "env": env_id, "trace": trace,
            "eval_curve": result["eval_curve"], "fps": result["fps"],
            "overrides": result["settings"]["overrides"]}


def thirds(trace: list[dict], key: str = "kl") -> list[float]:
    """The mean of ``key`` over the first, middle and last third of the iterations (NaN
    for a third with none: a run of fewer than three).

    Example:
        >>> thirds([{"kl": v} for v in [1, 1, 2, 2, 3, 3]])
        [1.0, 2.0, 3.0]
        >>> thirds([{"kl": 1.0}, {"kl": 2.0}])
        [nan, 1.0, 2.0]
    """
    n = len(trace)
    cuts = [0, n // 3, 2 * n // 3, n]
    return [statistics.fmean(t[key] for t in trace[a:b]) if b > a else math.nan
            for a, b in pairwise(cuts)]


def table(records: list[dict]) -> str:
    """Medians over seeds, one row per library."""
    def kl(x: float) -> str:
        return f"{x:.2e}"

    lines = ["| library | seeds | mean KL per iteration, first / middle / last third | "
             "last iteration's KL | clip fraction, last third | penalty 1/t_k, last | "
             "policy entropy, first / middle / last third | "
             "stable from (per seed) | final eval return |",
             "|---|---|---|---|---|---|---|---|---|"]
    for lib in dict.fromkeys(r["library"] for r in records):
        runs = [r for r in records if r["library"] == lib]
        per = [thirds(r["trace"]) for r in runs]
        med = [statistics.median(p[i] for p in per) for i in range(3)]
        last = statistics.median(r["trace"][-1]["kl"] for r in runs)
        clip = (f"{statistics.median(thirds(r['trace'], 'clip_fraction')[2] for r in runs):.3f}"
                if "clip_fraction" in runs[0]["trace"][0] else "—")
        penalty = (f"{runs[0]['trace'][-1]['penalty']:.1f}"
                   if "penalty" in runs[0]["trace"][0] else "—")
        ent = [statistics.median(thirds(r["trace"], "entropy")[i] for r in runs)
               for i in range(3)]
        threshold = THRESHOLDS[runs[0]["env"]]
        stable = [first_and_stable(r["eval_curve"], threshold)[1] for r in runs]
        shown = " / ".join("never" if s is None else f"{s:,}" for s in stable)
        final = statistics.median(r["eval_curve"][-1][1] for r in runs)
        lines.append(f"| {lib} | {len(runs)} | {' / '.join(kl(m) for m in med)} | {kl(last)} | "
                     f"{clip} | {penalty} | {' / '.join(f'{e:.3f}' for e in ent)} | "
                     f"{shown} | {final:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="Acrobot-v1", choices=sorted(GROUPS))
    p.add_argument("--seeds", default="0-4", help="FIRST-LAST or a comma list")
    p.add_argument("--directions", default="reverse",
                   help="MDPO's KL directions, comma-separated: reverse, forward")
    p.add_argument("--frames", type=int, default=100_000, help="each run's budget")
    p.add_argument("--override", action="append", default=[], metavar="KEY=VALUE",
                   help="a Hydra override of recipes/mdpo's config for both updates "
                        "(repeatable), e.g. optim.lr=0.002")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    directions = args.directions.split(",")
    if bad := [d for d in directions if d not in ("reverse", "forward")]:
        raise SystemExit(f"--directions: reverse or forward, got {bad[0]!r}")
    if args.frames < 1:
        raise SystemExit(f"--frames must be ≥ 1, got {args.frames}")
    commit = git_commit(args.out)
    records = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            for direction in directions:
                records.append(run_mdpo(args.env, seed, direction, args.frames, args.override,
                                        Path(tmp) / f"mdpo_{direction}_{seed}"))
            records.append(run_ppo(args.env, seed, args.frames, args.override,
                                   Path(tmp) / f"ppo_{seed}.json"))
            print(f"seed {seed} done", flush=True)
    if (now := git_commit(args.out)) != commit:
        commit = f"{commit} (at the end: {now})"
    command = recorded_command("step_size_trace.py", argv)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    changed = f" with {' '.join(args.override)}" if args.override else ""
    header = (f"MDPO's penalty against TorchRL PPO's clip on {args.env}, the same settings "
              f"(`recipes/mdpo`, env group `{GROUPS[args.env]}`{changed}), seeds {args.seeds}; "
              f"{date.today()}, commit {commit}, `{command}`.\n\n")
    (args.out / "table.md").write_text(header + table(records))
    (args.out / "meta.json").write_text(json.dumps(
        {"date": str(date.today()), "commit": commit, "command": command,
         "machine": machine()}, indent=1) + "\n")
    print(header + table(records))


if __name__ == "__main__":
    main()
