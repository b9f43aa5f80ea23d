"""Several seed sweeps side by side: one markdown table from their result folders.

    bash .ci/venv python benchmarks/sweep_table.py \\
        benchmarks/results/mdpo_lr_schedule_tuning/acro_* --out table.md

Each folder is one ``benchmarks/seed_sweep.py`` result (``runs.jsonl`` and
``meta.json``). A row gives the sweep's overrides (from its recorded command), its
commit, how many seeds are stable at the protocol's threshold, the median frames to a
stable threshold (a seed that never gets there counts as never, above every frame
count), the median first evaluation at or above it, how many evaluations after that
first one fall below it again, the failing seeds and the median training frames/s.
Sweeps scored with ``--final-episodes`` add the median and the worst of their seeds'
final-policy means. ``--pool`` joins folders with the same env and overrides into one
row (a round run as two halves side by side, ``base_a`` and ``base_b``). Written from
the files alone, so a table in the docs can be regenerated.

Example:
    >>> dip_count([(0, -500.0), (5000, -90.0), (10000, -120.0), (15000, -80.0)], -100.0)
    (1, 2)
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections.abc import Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from protocol import THRESHOLDS, first_and_stable  # noqa: E402

NEVER = float("inf")


def dip_count(curve: Sequence[Sequence[float]], threshold: float) -> tuple[int, int]:
    """(evaluations below ``threshold`` after the first at or above it, evaluations after
    that first one); (0, 0) when it never gets there."""
    first, _ = first_and_stable(curve, threshold)
    if first is None:
        return 0, 0
    later = [ret for frame, ret in curve if frame > first]
    return sum(ret < threshold for ret in later), len(later)


def overrides(command: str) -> str:
    """The Hydra overrides after ``--`` in a recorded seed_sweep command, or "none"."""
    return command.split(" -- ", 1)[1] if " -- " in command else "none"


def _frames(value: float) -> str:
    return "never" if value == NEVER else f"{value:,.0f}"


def row(folder: Path | Sequence[Path]) -> dict:
    """One sweep's statistics, from ``folder/runs.jsonl`` and ``folder/meta.json``; a list
    of folders (the same env and overrides) pools their seeds into one row."""
    folders = [folder] if isinstance(folder, Path) else list(folder)
    runs, commits, commands = [], [], set()
    for f in folders:
        lines = (f / "runs.jsonl").read_text().splitlines()
        if not lines:
            raise SystemExit(f"{f}/runs.jsonl has no runs")
        runs += [json.loads(line) for line in lines]
        meta = json.loads((f / "meta.json").read_text())
        commands.add(overrides(meta["command"]))
        commits += [meta["commit"]] if meta["commit"] not in commits else []
    if len(commands) != 1:
        raise SystemExit(f"--pool: {', '.join(f.name for f in folders)} have different "
                         f"overrides: {sorted(commands)}")
    envs = {run["env"] for run in runs}
    if len(envs) != 1:
        raise SystemExit(f"{' + '.join(str(f) for f in folders)}: one env per sweep, "
                         f"got {sorted(envs)}")
    env = envs.pop()
    threshold = THRESHOLDS[env]
    stable, first, dips, after = [], [], 0, 0
    for run in runs:
        f, s = first_and_stable(run["eval_curve"], threshold)
        first.append(NEVER if f is None else f)
        stable.append(NEVER if s is None else s)
        below, total = dip_count(run["eval_curve"], threshold)
        dips, after = dips + below, after + total
    scores = [run.get("final_policy_return") for run in runs]
    return {
        "folder": " + ".join(f.name for f in folders), "env": env,
        "overrides": commands.pop(), "commit": ", ".join(commits), "seeds": len(runs),
        "stable": sum(s != NEVER for s in stable),
        "median_stable": statistics.median(stable), "median_first": statistics.median(first),
        "dips": dips, "after_first": after,
        "failing": [run["seed"] for run, s in zip(runs, stable, strict=True) if s == NEVER],
        "median_fps": statistics.median(run["fps"] for run in runs),
        "final_policy": (None if None in scores
                         else (statistics.median(scores), min(scores))),
    }


def table(rows: Sequence[dict]) -> str:
    scored = any(r.get("final_policy") is not None for r in rows)
    lines = ["| sweep | env | overrides | commit | stable | median frames to stable | "
             "median first ≥ threshold | below it again, after the first | failing seeds | "
             "median frames/s |" + (" final policy: median, worst seed |" if scored else ""),
             "|---|---|---|---|---|---|---|---|---|---|" + ("---|" if scored else "")]
    for r in rows:
        failing = ", ".join(map(str, r["failing"])) or "none"
        final = r.get("final_policy")
        lines.append(
            f"| `{r['folder']}` | {r['env']} | `{r['overrides']}` | {r['commit']} | "
            f"{r['stable']} of {r['seeds']} | {_frames(r['median_stable'])} | "
            f"{_frames(r['median_first'])} | {r['dips']} of {r['after_first']} | {failing} | "
            f"{r['median_fps']:,.0f} |"
            + ((" – |" if final is None else f" {final[0]:.1f}, {final[1]:.1f} |")
               if scored else ""))
    return "\n".join(lines) + "\n"


def pooled(folders: Sequence[Path]) -> list[list[Path]]:
    """``folders`` grouped by env and overrides, in the order each group first appears."""
    groups: dict[tuple[str, str], list[Path]] = {}
    for folder in folders:
        meta = json.loads((folder / "meta.json").read_text())
        env = json.loads((folder / "runs.jsonl").read_text().splitlines()[0])["env"]
        groups.setdefault((env, overrides(meta["command"])), []).append(folder)
    return list(groups.values())


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+", type=Path, help="seed_sweep.py result folders")
    p.add_argument("--out", type=Path, default=None, help="write the table here too")
    p.add_argument("--pool", action="store_true",
                   help="one row per env and overrides, pooling the folders' seeds")
    args = p.parse_args(argv)
    missing = [str(f) for f in args.folders if not (f / "runs.jsonl").exists()]
    if missing:
        p.error(f"not a seed_sweep.py result folder (no runs.jsonl): {', '.join(missing)}")
    groups = pooled(args.folders) if args.pool else [[f] for f in args.folders]
    text = table([row(group) for group in groups])
    if args.out is not None:
        args.out.write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main()
