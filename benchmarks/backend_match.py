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
last 10% of frames): each set's mean ± standard error and range, the difference candidate
− reference with a bootstrap 95% interval and a two-sided permutation-test p-value
(``kl_direction.compare``, the runs of the two sets taken as independent), and, over the
seeds both sets ran, a paired permutation test (``kl_direction.compare_paired``: a seed's
two runs start from the same networks and env seeds). "Within noise" reads as an
interval that holds 0; with a handful of seeds a set, that rules out differences larger
than the seed-to-seed spread, and proves no equality. The ranges are shown, not tested:
runs drawn from one distribution often fall outside another set's range (for n reference
and m candidate runs, all m lie inside with chance n(n − 1) / ((n + m)(n + m − 1)): 0.36
for 5 and 3). The action shares sum to 1, so their rows are not independent.

The files must agree on what they measured: the same number of final-policy episodes,
the same late fraction, the same frames per run, env and number of actions; a run may
appear once. Anything else is refused with one line, before anything is written.

Writes backend_match.json (with the commit and command) and backend_match.md into --out.
Reported, never asserted.
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import json
import math
import os
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from run import git_commit  # noqa: E402


@functools.cache
def _kl_direction():  # recipes/trpo/kl_direction.py, loaded once
    spec = importlib.util.spec_from_file_location(
        "recipes_kl_direction", ROOT / "recipes" / "trpo" / "kl_direction.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def runs_of(path: Path, direction: str) -> tuple[list[dict], dict]:
    """The per-run records of ``direction`` in a ``kl_direction.json`` (its own runs and
    the ones it pooled), and the file's settings; ``ValueError`` naming the file and run
    for a file that is not such an analysis."""
    try:
        result = json.loads(Path(path).read_text())
        records = result["per_run"]
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{path}: not a kl_direction.json analysis ({error})") from None
    for i, record in enumerate(records):
        missing = [key for key in ("dir", "direction") if key not in record]
        if missing:
            raise ValueError(f"{path}: run #{i} has no {missing[0]!r}")
    chosen = [{**r, "dir": os.path.normpath(r["dir"]), "source": str(path)}
              for r in records if r["direction"] == direction]
    if not chosen:
        raise ValueError(f"{path}: no {direction} runs")
    return chosen, {"final_episodes": result.get("final_episodes"),
                    "late_fraction": result.get("late_fraction")}


def check_comparable(records: list[dict]) -> None:
    """``ValueError`` (one line) unless the records can be compared: each run once, one
    env, one number of actions, one run length, and finite values."""
    counts = Counter(r["dir"] for r in records)
    twice = sorted(d for d, n in counts.items() if n > 1)
    if twice:
        raise ValueError(f"a run is counted twice: {', '.join(twice)}")
    for key, what in (("env", "envs"), ("frames", "run lengths")):
        seen = {r[key] for r in records if r.get(key) is not None}
        if len(seen) > 1:
            raise ValueError(f"the runs have different {what}: {sorted(map(str, seen))}")
    actions = {len(r["late_action_shares"]) for r in records if r.get("late_action_shares")}
    if len(actions) > 1:
        raise ValueError(f"the runs have different numbers of actions: {sorted(actions)}")
    for label, value in _kl_direction().quantities(records, None).items():
        for r in records:
            v = value(r)
            if v is not None and not math.isfinite(v):
                raise ValueError(f"{r['source']}: run {r['dir']} has {label} = {v}")


def _seed(record: dict) -> str | None:
    """"seed S" from the run's folder name (``kl_direction.run_key``), else None."""
    seed = _kl_direction().run_key({"direction": "", **record})[1]
    return seed if seed.startswith("seed ") else None


def match(reference: list[dict], candidate: list[dict],
          action_names: list[str] | None = None) -> dict:
    """Per quantity: both sets' values and ranges, candidate − reference (``difference``,
    ``ci95``, ``p_value``) and the paired test over shared seeds (``n_pairs``,
    ``paired_p_value``).

    Example:
        >>> ref = [{"dir": f"g/forward_seed{i}", "final_sampled_return": v}
        ...        for i, v in enumerate((1.0, 2.0, 3.0))]
        >>> new = [{"dir": f"n/forward_seed{i}", "final_sampled_return": v}
        ...        for i, v in enumerate((2.0, 3.0))]
        >>> row = match(ref, new)["final sampled return"]
        >>> row["difference"], row["candidate_range"], row["n_pairs"]
        (0.5, [2.0, 3.0], 2)
    """
    kl = _kl_direction()
    table = {}
    for label, value in kl.quantities(reference + candidate, action_names).items():
        ref = [value(r) for r in reference if value(r) is not None]
        new = [value(r) for r in candidate if value(r) is not None]
        if not ref or not new:
            continue
        tested = kl.compare(ref, new)  # its "reverse" is the candidate: candidate − reference
        by_seed = {}  # seed → value, for the seeds a set ran once (twice: unpaired)
        for side, records in (("reference", reference), ("candidate", candidate)):
            seeds = [(_seed(r), value(r)) for r in records
                     if _seed(r) is not None and value(r) is not None]
            once = Counter(seed for seed, _ in seeds)
            by_seed[side] = {seed: v for seed, v in seeds if once[seed] == 1}
        pairs = [(v, by_seed["candidate"][seed]) for seed, v in by_seed["reference"].items()
                 if seed in by_seed["candidate"]]
        table[label] = {"reference": ref, "candidate": new,
                        "difference": tested["difference"], "ci95": tested["ci95"],
                        "p_value": tested["p_value"], **kl.compare_paired(pairs),
                        "reference_range": [min(ref), max(ref)],
                        "candidate_range": [min(new), max(new)]}
    return table


def stratified_compare(strata: list[tuple[list[float], list[float]]], resamples: int = 10_000,
                       seed: int = 0) -> dict:
    """candidate − reference over several strata (here the two KL directions): the
    strata's differences of means, averaged with weights w = n_ref·n_cand / (n_ref +
    n_cand) (each stratum as much as its sample sizes tell), a percentile bootstrap 95%
    interval (each stratum's two sets resampled within themselves) and a two-sided
    permutation p that swaps the set labels only within a stratum (exact when the
    arrangements are at most 200,000, else ``resamples`` random ones). A difference
    between the strata (one direction scoring higher, and run more on one side) so
    cannot pass for one between the sets. ``strata`` holds, per stratum, (reference
    values, candidate values).

    Example:
        >>> out = stratified_compare([([1.0, 2.0], [3.0, 4.0]), ([10.0, 11.0], [12.0, 13.0])])
        >>> out["difference"], out["n_arrangements"], round(out["p_value"], 4)
        (2.0, 36, 0.0556)
    """
    import itertools

    import numpy as np

    cells = [(np.asarray(r, dtype=float), np.asarray(c, dtype=float)) for r, c in strata]
    if any(len(r) < 1 or len(c) < 1 for r, c in cells):
        raise ValueError("every stratum needs at least one value on each side")
    weights = np.array([len(r) * len(c) / (len(r) + len(c)) for r, c in cells])

    def pooled(parts) -> float:
        differences = np.array([c.mean() - r.mean() for r, c in parts])
        return float(weights @ differences / weights.sum())

    observed = pooled(cells)
    rng = np.random.default_rng(seed)
    boot = [pooled([(rng.choice(r, len(r)), rng.choice(c, len(c))) for r, c in cells])
            for _ in range(resamples)]
    pools = [np.concatenate([r, c]) for r, c in cells]
    arrangements = math.prod(math.comb(len(v), len(c))
                             for v, (_, c) in zip(pools, cells, strict=True))

    def split(values: np.ndarray, chosen) -> tuple[np.ndarray, np.ndarray]:
        mask = np.zeros(len(values), dtype=bool)
        mask[list(chosen)] = True
        return values[~mask], values[mask]

    if arrangements <= 200_000:
        per_stratum = [[split(v, chosen) for chosen in itertools.combinations(
            range(len(v)), len(c))] for v, (_, c) in zip(pools, cells, strict=True)]
        null = [pooled(parts) for parts in itertools.product(*per_stratum)]
    else:
        null = [pooled([split(v, rng.choice(len(v), len(c), replace=False))
                        for v, (_, c) in zip(pools, cells, strict=True)]) for _ in range(resamples)]
    extreme = np.abs(np.asarray(null)) >= abs(observed) - 1e-12
    low, high = np.percentile(boot, [2.5, 97.5])
    return {"difference": float(observed), "ci95": [float(low), float(high)],
            "p_value": float(extreme.mean()), "n_arrangements": int(arrangements),
            "exact": arrangements <= 200_000}


def match_both(reference: dict[str, list[dict]], candidate: dict[str, list[dict]],
               action_names: list[str] | None = None) -> dict:
    """Per quantity, candidate − reference with both directions' runs
    (:func:`stratified_compare`, the directions as strata), and each direction's own
    difference of means. ``reference`` and ``candidate`` map a direction to its runs."""
    kl = _kl_direction()
    everything = [r for runs in (*reference.values(), *candidate.values()) for r in runs]
    table = {}
    for label, value in kl.quantities(everything, action_names).items():
        strata, per_direction = [], {}
        for direction in reference:
            ref = [value(r) for r in reference[direction] if value(r) is not None]
            new = [value(r) for r in candidate[direction] if value(r) is not None]
            if ref and new:
                strata.append((ref, new))
                per_direction[direction] = {"reference": ref, "candidate": new,
                                            "difference": sum(new) / len(new)
                                            - sum(ref) / len(ref)}
        if strata:
            table[label] = {**stratified_compare(strata), "by_direction": per_direction,
                            "reference": [v for r, _ in strata for v in r],
                            "candidate": [v for _, c in strata for v in c]}
    return table


def both_to_markdown(table: dict, names: tuple[str, str]) -> str:
    reference, candidate = names
    directions = list(next(iter(table.values()))["by_direction"]) if table else []
    lines = [f"| quantity | {reference} (n) | {candidate} (n) | {candidate} − {reference}, "
             f"both directions | bootstrap 95% interval | permutation p within directions | "
             + " | ".join(f"{d}: {candidate} − {reference}" for d in directions) + " |",
             "|---|---|---|---|---|---|" + "---|" * len(directions)]

    def mean(values: list[float]) -> str:
        return f"{sum(values) / len(values):.3g} ({len(values)})"

    for label, row in table.items():
        low, high = row["ci95"]
        lines.append(f"| {label} | {mean(row['reference'])} | {mean(row['candidate'])} | "
                     f"{row['difference']:+.3g} | [{low:+.3g}, {high:+.3g}] | "
                     f"{row['p_value']:.3g} | " + " | ".join(
                         f"{row['by_direction'][d]['difference']:+.3g}"
                         if d in row["by_direction"] else "—" for d in directions) + " |")
    return "\n".join(lines) + "\n"


def to_markdown(table: dict, names: tuple[str, str]) -> str:
    import numpy as np

    def summary(values: list[float]) -> str:
        v = np.asarray(values, dtype=float)
        se = f"{v.std(ddof=1) / np.sqrt(len(v)):.2g}" if len(v) > 1 else "—"
        return f"{v.mean():.3g} ± {se} ({len(v)})"

    reference, candidate = names
    lines = [f"| quantity | {reference} (mean ± s.e., n) | {candidate} | {candidate} − "
             f"{reference} | bootstrap 95% interval | permutation p | paired p (pairs) | "
             f"{reference} range | {candidate} range |", "|---|---|---|---|---|---|---|---|---|"]
    for label, row in table.items():
        tested = len(row["reference"]) > 1 and len(row["candidate"]) > 1
        low, high = row["ci95"]
        interval, p = (f"[{low:+.3g}, {high:+.3g}]", f"{row['p_value']:.3g}") if tested else (
            "—", "—")
        paired = (f"{row['paired_p_value']:.3g} ({row['n_pairs']})"
                  if row["n_pairs"] >= 2 else "—")
        (r0, r1), (c0, c1) = row["reference_range"], row["candidate_range"]
        lines.append(f"| {label} | {summary(row['reference'])} | {summary(row['candidate'])} "
                     f"| {row['difference']:+.3g} | {interval} | {p} | {paired} | "
                     f"{r0:.3g}–{r1:.3g} | {c0:.3g}–{c1:.3g} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="backend_match.py",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--reference", type=Path, nargs="+", required=True,
                        help="kl_direction.json files of the reference runs")
    parser.add_argument("--candidate", type=Path, nargs="+", required=True,
                        help="kl_direction.json files of the runs to compare with them")
    parser.add_argument("--direction", choices=("forward", "reverse", "both"),
                        default="forward",
                        help="both: the two directions' runs together, the directions "
                             "as strata (backend_match_both.json)")
    parser.add_argument("--names", nargs=2, default=None, metavar=("REFERENCE", "CANDIDATE"),
                        help="the two sets' labels (default: the first files' folder names)")
    parser.add_argument("--action-names", nargs="+", default=None)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    directions = ("forward", "reverse") if args.direction == "both" else (args.direction,)
    sets, settings = {}, {}
    by_direction = {side: {d: [] for d in directions} for side in ("reference", "candidate")}
    for side in ("reference", "candidate"):
        sets[side] = []
        for path in getattr(args, side):
            if not path.is_file():
                parser.error(f"--{side} {path}: no such file")
            for direction in directions:
                try:
                    records, settings[path] = runs_of(path, direction)
                except ValueError as error:
                    parser.error(f"--{side} {error}")
                sets[side] += records
                by_direction[side][direction] += records
    for key, what in (("final_episodes", "numbers of final-policy episodes"),
                      ("late_fraction", "late fractions")):
        if len({s[key] for s in settings.values()}) > 1:
            parser.error(f"the files have different {what}: "
                         + ", ".join(f"{p} {s[key]}" for p, s in settings.items()))
    try:
        check_comparable(sets["reference"] + sets["candidate"])
    except ValueError as error:
        parser.error(str(error))
    names = tuple(args.names or (args.reference[0].parent.name, args.candidate[0].parent.name))
    if args.direction == "both":
        table = match_both(by_direction["reference"], by_direction["candidate"],
                           args.action_names)
        name, markdown = "backend_match_both", both_to_markdown(table, names)
    else:
        table = match(sets["reference"], sets["candidate"], args.action_names)
        name, markdown = "backend_match", to_markdown(table, names)
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"command": " ".join(["python benchmarks/backend_match.py",
                                   *(sys.argv[1:] if argv is None else argv)]),
              "analysed_at_commit": git_commit(args.out), "direction": args.direction,
              "names": list(names),
              "runs": {side: [{key: r.get(key) for key in
                               ("dir", "source", "pooled_from", "code_version")}
                              for r in records] for side, records in sets.items()},
              "final_episodes": next(iter(settings.values()))["final_episodes"],
              "comparison": table}
    (args.out / f"{name}.json").write_text(json.dumps(result, indent=1))
    (args.out / f"{name}.md").write_text(markdown)
    print(markdown)
    return result


if __name__ == "__main__":
    main()
