"""The benchmark protocol (shared/PEERS.md), shared by every runner and the report.

Frames are environment transitions summed over parallel envs. Evaluations happen at frame
0 and every ``interval`` frames at update boundaries: ``episodes`` episodes of the
deterministic policy on separate envs, env ``i`` seeded ``10000 + 10·seed + i`` once (runs
with different seeds evaluate on disjoint envs; before 2026-12-21 it was ``seed + 10000 + i``,
``EVAL_SEEDING_BEFORE``, which made seeds s and s + 1 share 9 of their 10 envs), and each
evaluation plays each env's next start (ours and the peers' the same starts since
2026-12-22; before, ours skipped a start per ended episode); evaluation time is excluded
from training time.
Frames-to-threshold is reported as the first evaluation at or above the threshold and as
the frame from which every later evaluation stays there.

Example:
    >>> first_and_stable([(0, 10.0), (5000, 480.0), (10000, 400.0), (15000, 500.0)], 475)
    (5000, 15000)
    >>> iqm([1.0, 2.0, 3.0, 4.0, 100.0, 5.0, 6.0, 7.0])
    4.5
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

THRESHOLDS = {"CartPole-v1": 475.0, "Acrobot-v1": -100.0, "Pendulum-v1": -200.0}
EVAL_INTERVAL = 5_000
EVAL_EPISODES = 10
EVAL_SEEDING = "env i seeded 10000 + 10·seed + i once, disjoint across seeds"
EVAL_SEEDING_BEFORE = "envs seeded seed + 10000 once"
"""How result files whose meta.json has no ``eval_seeding`` were evaluated."""


def first_and_stable(curve: Sequence[Sequence[float]], threshold: float):
    """(first frame with return ≥ threshold, frame from which all later ones are ≥),
    each ``None`` when it never happens."""
    first = next((int(f) for f, r in curve if r >= threshold), None)
    stable = None
    for frame, ret in reversed(curve):
        if ret < threshold:
            break
        stable = int(frame)
    return first, stable


def median(values: Sequence[float]) -> float:
    v = sorted(values)
    n = len(v)
    return float("nan") if n == 0 else (v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2]))


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean: the mean of the middle 50% (Agarwal et al. 2021)."""
    v = sorted(values)
    n = len(v)
    if n == 0:
        return float("nan")
    lo, hi = n // 4, n - n // 4
    middle = v[lo:hi] or v
    return sum(middle) / len(middle)


def bootstrap_ci(
    values: Sequence[float],
    statistic: Callable[[Sequence[float]], float] = median,
    level: float = 0.95,
    resamples: int = 2000,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic`` over ``values``
    (``scipy.stats.bootstrap``, ``method="percentile"``). Identical values give a
    zero-width interval (scipy would warn and return NaN)."""
    if not values:
        return (float("nan"), float("nan"))
    if len(set(values)) == 1:
        return (float(values[0]), float(values[0]))
    import numpy as np
    from scipy.stats import bootstrap

    result = bootstrap((np.asarray(values, dtype=float),), lambda x: statistic(list(x)),
                       vectorized=False, n_resamples=resamples, confidence_level=level,
                       method="percentile", rng=np.random.default_rng(seed))
    interval = result.confidence_interval
    return (float(interval.low), float(interval.high))


def recipe_summary(script: Path, overrides: Sequence[str], *, cwd: Path,
                   env: Mapping[str, str] | None = None, label: str = "") -> dict:
    """Run a recipe (``python script overrides...``) with its run folder in a temporary
    directory, and return its ``summary.json``; the folder is removed afterwards. A failed
    run raises ``RuntimeError`` with ``label`` and the end of its stderr. ``env`` is added to
    this process's environment.

    The benchmarks that time a recipe (frames/s from its summary: training time,
    evaluation excluded) all run it this way.
    """
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        proc = subprocess.run([sys.executable, str(script), *overrides,
                               f"hydra.run.dir={run_dir}"],
                              cwd=cwd, capture_output=True, text=True,
                              env=os.environ | dict(env or {}))
        if proc.returncode != 0:
            raise RuntimeError(f"{label or Path(script).parent.name} run failed:\n"
                               f"{proc.stderr[-2000:]}")
        return json.loads((run_dir / "summary.json").read_text())


def paired_rounds(cases: Sequence[str], measure: Callable[[str, int], dict], rounds: int,
                  baseline: str) -> dict:
    """Time every case once per round, in order, ``rounds`` times, and compare each case
    with ``baseline`` within its round: runs seconds apart share a noisy machine's drift,
    so the ratio of their frames/s cancels most of it. ``measure(case, round)`` runs one
    and returns its record, with ``fps``.

    Returns ``runs`` (the records, in the order run), ``median_fps`` (case → median over
    rounds), ``ratios`` (case → the per-round ratios ÷ ``baseline``) and ``median_ratios``.

    Example:
        >>> speed = {"slow": 100.0, "fast": 150.0}
        >>> out = paired_rounds(["slow", "fast"], lambda c, r: {"fps": speed[c] + r}, 2,
        ...                     "slow")
        round 0: slow 100 frames/s
        round 0: fast 150 frames/s
        round 1: slow 101 frames/s
        round 1: fast 151 frames/s
        >>> out["median_fps"], [round(x, 4) for x in out["ratios"]["fast"]]
        ({'slow': 100.5, 'fast': 150.5}, [1.5, 1.495])
    """
    if baseline not in cases:
        raise ValueError(f"the baseline {baseline!r} is not among the cases {list(cases)}")
    runs, fps = [], {case: [] for case in cases}
    for r in range(rounds):
        for case in cases:
            runs.append(measure(case, r))
            fps[case].append(float(runs[-1]["fps"]))
            print(f"round {r}: {case} {fps[case][-1]:,.0f} frames/s", flush=True)
    ratios = {case: [x / b for x, b in zip(fps[case], fps[baseline], strict=True)]
              for case in cases if case != baseline}
    return {"runs": runs, "median_fps": {c: statistics.median(v) for c, v in fps.items()},
            "ratios": ratios,
            "median_ratios": {c: statistics.median(v) for c, v in ratios.items()}}


def recorded_command(script: str, argv: Sequence[str]) -> str:
    """The command line a result records: ``bash .ci/venv python benchmarks/<script>`` and
    its arguments, less ``--out`` and its value (a path of this machine).

    Example:
        >>> recorded_command("x.py", ["--quick", "--out", "/tmp/r", "--envs=a"])
        'bash .ci/venv python benchmarks/x.py --quick --envs=a'
    """
    shown = [a for i, a in enumerate(argv)
             if not (a == "--out" or a.startswith("--out=") or (i and argv[i - 1] == "--out"))]
    return " ".join([f"bash .ci/venv python benchmarks/{script}", *shown])


def write_result(out: Path, name: str, result, markdown: str) -> str:
    """Write ``out/<name>.json`` (``result``, indented) and ``out/<name>.md``
    (``markdown``), print the markdown and return it: the two files every timing script
    leaves in benchmarks/results/.

    Example:
        >>> import tempfile
        >>> folder = Path(tempfile.mkdtemp())
        >>> _ = write_result(folder, "x", {"a": 1}, "| a |")
        | a |
        >>> sorted(p.name for p in folder.iterdir())
        ['x.json', 'x.md']
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(result, indent=1) + "\n")
    (out / f"{name}.md").write_text(markdown)
    print(markdown)
    return markdown


def missing_as(values: Sequence[float | None], budget: float) -> list[float]:
    """Runs that never reach a threshold count as the full budget (a lower bound)."""
    return [budget if v is None else float(v) for v in values]
