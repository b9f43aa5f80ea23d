"""Do two sets of training runs learn the same thing? The runs of one KL direction in two
``kl_direction.json`` analyses (say, the gymnasium and the native Atari backend),
compared run for run on what the report's experiment measures.

    bash .ci/venv python benchmarks/backend_match.py \\
        --reference benchmarks/results/kl_direction_breakout_seeds0_4/kl_direction.json \\
        --candidate benchmarks/results/breakout_native_seeds0_2/kl_direction.json \\
        --direction forward --action-names NOOP FIRE RIGHT LEFT \\
        --out benchmarks/results/breakout_native_seeds0_2

For each quantity of ``recipes/trpo/kl_direction.py``'s per-run records (the final
policy's mean sampled return, its final mean entropy, the share of each action over the
last 10% of frames): each set's mean ± standard error, the difference candidate −
reference with a bootstrap 95% interval and a two-sided permutation-test p-value (runs
are independent across the sets: ``kl_direction.compare``), each set's range, and whether
every candidate run lies within the reference runs' range. "Within noise" is the reading
where the interval holds 0, and the candidate runs lie within the reference runs' range;
with a handful of seeds a set, that is a statement about differences larger than the
seed-to-seed spread, not a proof of equality.

Writes backend_match.json (with the commit and command) and backend_match.md into --out.
Reported, never asserted.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from run import git_commit  # noqa: E402


def _kl_direction():
    spec = importlib.util.spec_from_file_location(
        "recipes_kl_direction", ROOT / "recipes" / "trpo" / "kl_direction.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def runs_of(path: Path, direction: str) -> tuple[list[dict], dict]:
    """The per-run records of ``direction`` in a ``kl_direction.json`` (its own runs and
    the ones it pooled), and the file's settings."""
    result = json.loads(Path(path).read_text())
    records = [r for r in result["per_run"] if r["direction"] == direction]
    if not records:
        raise ValueError(f"{path}: no {direction} runs")
    return records, {"final_episodes": result.get("final_episodes"),
                     "late_fraction": result.get("late_fraction")}


def quantities(action_names: list[str] | None, n_actions: int) -> dict:
    """label → the value a per-run record gives (None where it has none)."""
    table = {"final sampled return": lambda r: r.get("final_sampled_return"),
             "final policy entropy (nats)": lambda r: r.get("final_policy_entropy")}
    for i in range(n_actions):
        name = action_names[i] if action_names and i < len(action_names) else f"action {i}"
        table[f"share of {name}, last 10% of frames"] = (
            lambda r, i=i: r["late_action_shares"][i] if r.get("late_action_shares") else None)
    return table


def match(reference: list[dict], candidate: list[dict],
          action_names: list[str] | None = None) -> dict:
    """Per quantity: both sets' values, candidate − reference (``difference``, ``ci95``,
    ``p_value``), both ranges and ``within_reference_range``.

    Example:
        >>> ref = [{"final_sampled_return": v, "final_policy_entropy": 1.0} for v in (1, 2, 3)]
        >>> new = [{"final_sampled_return": v, "final_policy_entropy": 1.0} for v in (2, 3)]
        >>> row = match(ref, new)["final sampled return"]
        >>> row["difference"], row["within_reference_range"]
        (0.5, True)
    """
    compare = _kl_direction().compare
    shares = next((r["late_action_shares"] for r in reference + candidate
                   if r.get("late_action_shares")), None)
    table = {}
    for label, value in quantities(action_names, len(shares or [])).items():
        ref = [value(r) for r in reference if value(r) is not None]
        new = [value(r) for r in candidate if value(r) is not None]
        if not ref or not new:
            continue
        tested = compare(ref, new)  # its "reverse" is the candidate: candidate − reference
        table[label] = {"reference": ref, "candidate": new,
                        "difference": tested["difference"], "ci95": tested["ci95"],
                        "p_value": tested["p_value"],
                        "reference_range": [min(ref), max(ref)],
                        "candidate_range": [min(new), max(new)],
                        "within_reference_range": min(ref) <= min(new)
                        and max(new) <= max(ref)}
    return table


def to_markdown(table: dict, names: tuple[str, str]) -> str:
    import numpy as np

    def summary(values: list[float]) -> str:
        v = np.asarray(values, dtype=float)
        se = v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else float("nan")
        return f"{v.mean():.3g} ± {se:.2g} ({len(v)})"

    reference, candidate = names
    lines = [f"| quantity | {reference} (mean ± s.e., n) | {candidate} | {candidate} − "
             f"{reference} | bootstrap 95% interval | permutation p | {reference} range | "
             f"{candidate} range |", "|---|---|---|---|---|---|---|---|"]
    for label, row in table.items():
        low, high = row["ci95"]
        (r0, r1), (c0, c1) = row["reference_range"], row["candidate_range"]
        inside = "" if row["within_reference_range"] else " (outside)"
        lines.append(f"| {label} | {summary(row['reference'])} | {summary(row['candidate'])} "
                     f"| {row['difference']:+.3g} | [{low:+.3g}, {high:+.3g}] | "
                     f"{row['p_value']:.3g} | {r0:.3g}–{r1:.3g} | {c0:.3g}–{c1:.3g}{inside} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", type=Path, nargs="+", required=True,
                        help="kl_direction.json files of the reference runs")
    parser.add_argument("--candidate", type=Path, nargs="+", required=True,
                        help="kl_direction.json files of the runs to compare with them")
    parser.add_argument("--direction", choices=("forward", "reverse"), default="forward")
    parser.add_argument("--names", nargs=2, default=("gymnasium", "native"),
                        metavar=("REFERENCE", "CANDIDATE"), help="the two sets' labels")
    parser.add_argument("--action-names", nargs="+", default=None)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    sets, settings = {}, {}
    for side in ("reference", "candidate"):
        sets[side] = []
        for path in getattr(args, side):
            if not path.is_file():
                parser.error(f"--{side} {path}: no such file")
            try:
                records, settings[path] = runs_of(path, args.direction)
            except ValueError as error:
                parser.error(f"--{side} {error}")
            sets[side] += records
    if len({s["final_episodes"] for s in settings.values()}) > 1:
        parser.error("the files scored their final policies on different numbers of "
                     f"episodes: { {str(p): s['final_episodes'] for p, s in settings.items()} }")
    envs = {r.get("env") for r in sets["reference"] + sets["candidate"] if r.get("env")}
    if len(envs) > 1:
        parser.error(f"the runs are on different envs: {sorted(envs)}")
    dirs = [r["dir"] for r in sets["reference"]]
    shared = sorted({r["dir"] for r in sets["candidate"]} & set(dirs))
    if shared or len(set(dirs)) < len(dirs):
        parser.error(f"a run is counted twice: {shared or dirs}")
    table = match(sets["reference"], sets["candidate"], args.action_names)
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"command": " ".join(["python benchmarks/backend_match.py", *(argv or sys.argv[1:])]),
              "analysed_at_commit": git_commit(args.out), "direction": args.direction,
              "names": list(args.names),
              "reference_runs": dirs, "candidate_runs": [r["dir"] for r in sets["candidate"]],
              "comparison": table}
    (args.out / "backend_match.json").write_text(json.dumps(result, indent=1))
    (args.out / "backend_match.md").write_text(to_markdown(table, tuple(args.names)))
    print(to_markdown(table, tuple(args.names)))
    return result


if __name__ == "__main__":
    main()
