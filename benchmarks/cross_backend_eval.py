"""Is a backend's higher score in its policies or in its frames? Each run's final policy
scored on both Atari backends' frames, the same episode seeds on each.

    bash .ci/venv python benchmarks/cross_backend_eval.py \\
        outputs/kl_direction/breakout_native/reverse_seed0 ... \\
        outputs/kl_direction/breakout_gym_head/reverse_seed0 ... \\
        --out benchmarks/results/cross_backend_eval

Two things differ between a run on ``env.backend=gymnasium`` and one on
``env.backend=ale_vector``: the policy it trains, and the frames it is scored on (the
emulators' transitions are the same; the 64×64 resize kernel is not, docs/trpo.md item
11). Scoring every policy on both (``recipes/evaluate.py --override env.backend=...``:
the sampled policy, ``--episodes`` episodes seeded ``--seed`` + i) separates the two:

- per training backend and over every run, the paired difference *native frames −
  gymnasium frames* (mean, and ``kl_direction.compare_paired``'s sign-flip p-value):
  the frames' effect on the same policies;
- per evaluation backend, the difference *native-trained − gymnasium-trained*
  (``kl_direction.compare``: bootstrap 95% interval, permutation p): the policies'
  effect on the same frames;
- over every run, *own frames − the other backend's* (sign-flip p): whether a policy
  does better on the frames it trained on, whichever they are (the interaction).

``--repeat-action-probability 0`` scores without sticky actions, where the two
backends' emulators step alike bit for bit, so only the frames differ (with v5's 0.25
their sticky-action draws differ too).

A run's backend is its checkpoint's ``env.backend``. The runs must share the env id
(one network fits both backends' 4096-vectors). ``--pool-with FILE`` adds the runs an
earlier cross_backend_eval.json scored (its records keep ``pooled_from``), so runs
trained later join the analysis without being scored again; the file must have scored
the same ``--episodes`` and ``--seed``, and no run may appear twice; with no run
folders, the pooled runs are analysed again at this commit. Anything else is refused
with one line before any episode runs. Writes cross_backend_eval.json (the
commit, the command, every episode's return) and cross_backend_eval.md into --out.
Reported, never asserted.
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import json
import statistics
import sys
from pathlib import Path

import torch

from torchrl_mirror.envs import is_atari

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from protocol import recorded_command, write_result  # noqa: E402
from run import git_commit  # noqa: E402

BACKENDS = ("ale_vector", "gymnasium")


@functools.cache
def _script(path: str):
    spec = importlib.util.spec_from_file_location(f"recipes_{Path(path).stem}", ROOT / path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def last_checkpoint(run_dir: Path) -> tuple[Path, dict]:
    """The run's latest checkpoint and its config; ``ValueError`` naming the run folder
    when it has none or the checkpoint holds no Atari config."""
    checkpoints = sorted((run_dir / "checkpoints").glob("*.pt"))
    if not checkpoints:
        raise ValueError(f"{run_dir}: no checkpoints/*.pt")
    state = torch.load(checkpoints[-1], map_location="cpu", weights_only=False)
    config = state.get("config") if isinstance(state, dict) else None
    env = config.get("env", {}) if isinstance(config, dict) else {}
    if not is_atari(str(env.get("id"))) or env.get("backend") not in BACKENDS:
        raise ValueError(f"{checkpoints[-1]}: not an Atari run's checkpoint (an ALE env id "
                         f"and env.backend one of {list(BACKENDS)}), got env "
                         f"{env.get('id')!r}")
    return checkpoints[-1], config


def plan(run_dirs: list[Path]) -> list[dict]:
    """One record per run: folder, checkpoint, training backend, env id; ``ValueError``
    when a run appears twice or the runs' env ids differ."""
    records, seen = [], set()
    for run_dir in run_dirs:
        if run_dir.resolve() in seen:
            raise ValueError(f"{run_dir}: given twice")
        seen.add(run_dir.resolve())
        checkpoint, config = last_checkpoint(run_dir)
        records.append({"dir": str(run_dir), "checkpoint": str(checkpoint),
                        "trained_on": config["env"]["backend"], "env": config["env"]["id"],
                        "frames": None})
    envs = sorted({r["env"] for r in records})
    if len(envs) > 1:
        raise ValueError(f"runs: one env id, got {envs}")
    return records


def pooled(paths: list[Path], current: list[dict], episodes: int, seed: int,
           sticky: float | None = None) -> list[dict]:
    """The records of earlier cross_backend_eval.json files, each marked ``pooled_from``
    (one pooled by that file keeps its first source); ``ValueError`` naming the file when
    it scored other episodes or sticky actions, or repeats a run already at hand."""
    seen = {str(Path(r["dir"]).resolve()) for r in current}
    records = []
    for path in paths:
        try:
            result = json.loads(Path(path).read_text())
        except (OSError, ValueError) as err:
            raise ValueError(f"--pool-with: cannot read {str(path)!r} ({err})") from None
        if (result.get("episodes"), result.get("seed")) != (episodes, seed):
            raise ValueError(f"--pool-with: {path} scored {result.get('episodes')} episodes "
                             f"seeded {result.get('seed')}, this run {episodes} seeded {seed}")
        if result.get("repeat_action_probability") != sticky:
            raise ValueError(f"--pool-with: {path} scored with repeat_action_probability "
                             f"{result.get('repeat_action_probability')}, this run {sticky}")
        for record in result.get("records", []):
            returns = record.get("returns") if isinstance(record, dict) else None
            if (not isinstance(returns, dict) or record.get("trained_on") not in BACKENDS
                    or "dir" not in record or "env" not in record
                    or any(len(returns.get(b) or []) != episodes for b in BACKENDS)):
                raise ValueError(f"--pool-with: {path} holds a record without a dir, env, "
                                 f"trained_on and {episodes} returns on each backend")
            key = str(Path(record["dir"]).resolve())
            if key in seen:
                raise ValueError(f"--pool-with: {path} repeats the run {record['dir']}")
            seen.add(key)
            records.append({"pooled_from": str(path), **record})
    return records


def score(records: list[dict], episodes: int, seed: int, sticky: float | None = None) -> None:
    """Fill each record's ``returns[backend]``: its sampled policy on both backends
    (``sticky``: their sticky-action probability, None: the run's own)."""
    evaluate = _script("recipes/evaluate.py").evaluate
    extra = [] if sticky is None else [f"env.repeat_action_probability={sticky}"]
    for record in records:
        record["returns"] = {}
        for backend in BACKENDS:
            result = evaluate(record["checkpoint"], episodes, "sample", seed, None,
                              [f"env.backend={backend}", *extra])
            record["frames"] = result["frames"]
            record["returns"][backend] = result["returns"]
            print(f"{record['dir']} (trained on {record['trained_on']}) on {backend}: "
                  f"{result['mean']:.2f} ± {result['stderr']:.2f}", flush=True)


nan = float("nan")


def mean(values: list[float]) -> float:
    return statistics.fmean(values) if values else nan


def analyse(records: list[dict]) -> dict:
    """The 2×2 table of mean returns and the two kinds of difference (module docstring)."""
    kl = _script("recipes/trpo/kl_direction.py")
    means = {r["dir"]: {b: mean(r["returns"][b]) for b in BACKENDS} for r in records}
    groups = {t: [r for r in records if r["trained_on"] == t] for t in BACKENDS}
    table = {t: {b: mean([means[r["dir"]][b] for r in runs]) for b in BACKENDS}
             for t, runs in groups.items()}
    frames_effect = {}
    for trained_on, runs in {**groups, "all": records}.items():
        pairs = [(means[r["dir"]]["gymnasium"], means[r["dir"]]["ale_vector"]) for r in runs]
        frames_effect[trained_on] = {
            "native_minus_gymnasium_frames": mean([n - g for g, n in pairs]),
            **kl.compare_paired(pairs)}
    policy_effect = {}
    for evaluated_on in BACKENDS:
        native = [means[r["dir"]][evaluated_on] for r in groups["ale_vector"]]
        gym = [means[r["dir"]][evaluated_on] for r in groups["gymnasium"]]
        # compare(forward, reverse) gives reverse − forward: here native − gymnasium.
        policy_effect[evaluated_on] = (
            kl.compare(gym, native) if native and gym else
            {"difference": nan, "n_reverse": len(native), "n_forward": len(gym),
             "ci95": [nan, nan], "p_value": nan})
    other = {"ale_vector": "gymnasium", "gymnasium": "ale_vector"}
    home = [(means[r["dir"]][other[r["trained_on"]]], means[r["dir"]][r["trained_on"]])
            for r in records]
    home_advantage = {"own_minus_other_frames": mean([own - away for away, own in home]),
                      **kl.compare_paired(home)}
    return {"runs": len(records), "means": table, "per_run_means": means,
            "frames_effect": frames_effect, "policy_effect": policy_effect,
            "home_advantage": home_advantage}


def to_markdown(result: dict) -> str:
    def f(x: float) -> str:
        return "—" if x != x else f"{x:+.2f}"

    def g(x: float) -> str:
        return "—" if x != x else f"{x:.2f}"

    table, label = result["means"], {"ale_vector": "native", "gymnasium": "gymnasium"}
    n = {t: sum(1 for r in result["records"] if r["trained_on"] == t) for t in BACKENDS}
    lines = [f"# {result['env']}: final sampled policies on both backends' frames",
             "", f"{result['episodes']} episodes per policy and backend, seeded "
             f"{result['seed']} + i"
             + ("" if result.get("repeat_action_probability") is None else
                f", sticky actions {result['repeat_action_probability']}")
             + f"; commit {result['commit']}.", "",
             "| trained on (runs) | native frames | gymnasium frames | native − gymnasium "
             "frames | paired p |", "|---|---|---|---|---|"]
    overall = {b: mean([m[b] for m in result["per_run_means"].values()]) for b in BACKENDS}
    for t, means, runs in [*((t, table[t], n[t]) for t in BACKENDS),
                           ("all", overall, len(result["records"]))]:
        effect = result["frames_effect"][t]
        lines.append(f"| {label.get(t, 'either')} ({runs}) | {g(means['ale_vector'])} | "
                     f"{g(means['gymnasium'])} | "
                     f"{f(effect['native_minus_gymnasium_frames'])} | "
                     f"{effect['paired_p_value']:.3g} |")
    lines += ["", "| evaluated on | native-trained − gymnasium-trained | 95% interval | p |",
              "|---|---|---|---|"]
    for b in BACKENDS:
        c = result["policy_effect"][b]
        lines.append(f"| {label[b]} frames | {f(c['difference'])} | "
                     f"[{f(c['ci95'][0])}, {f(c['ci95'][1])}] | {c['p_value']:.3g} |")
    home = result["home_advantage"]
    lines += ["", f"Own frames − the other backend's, every run ({home['n_pairs']}): "
              f"{f(home['own_minus_other_frames'])}, paired p {home['paired_p_value']:.3g}."]
    lines += ["", "| run | trained on | native frames | gymnasium frames |", "|---|---|---|---|"]
    for r in result["records"]:
        m = result["per_run_means"][r["dir"]]
        lines.append(f"| {r['dir']} | {label[r['trained_on']]} | {m['ale_vector']:.2f} | "
                     f"{m['gymnasium']:.2f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="*", type=Path,
                        help="training run folders (none: analyse --pool-with's runs again)")
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--seed", type=int, default=20_000)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--pool-with", type=Path, action="append", default=[],
                        metavar="FILE", help="an earlier cross_backend_eval.json whose runs "
                        "join these (repeatable)")
    parser.add_argument("--repeat-action-probability", type=float, default=None,
                        metavar="P", help="sticky actions on both backends (default: the "
                        "runs' own, v5's 0.25); 0 makes the emulators' dynamics the same")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    sticky = args.repeat_action_probability
    try:
        if args.episodes < 2:
            raise ValueError(f"--episodes: must be ≥ 2, got {args.episodes}")
        if sticky is not None and not 0 <= sticky <= 1:
            raise ValueError(f"--repeat-action-probability: must be in [0, 1], got {sticky}")
        if not args.runs and not args.pool_with:
            raise ValueError("runs: give run folders, or --pool-with files to analyse again")
        records = plan(args.runs)
        earlier = pooled(args.pool_with, records, args.episodes, args.seed, sticky)
        if not records + earlier:
            raise ValueError("--pool-with: the files hold no runs to analyse")
        envs = sorted({r["env"] for r in records + earlier})
        if len(envs) > 1:
            raise ValueError(f"--pool-with: one env id, got {envs}")
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    torch.set_num_threads(args.threads)
    score(records, args.episodes, args.seed, sticky)
    result = {"commit": git_commit(), "command": recorded_command(Path(__file__).name, argv),
              "env": (records + earlier)[0]["env"], "episodes": args.episodes,
              "seed": args.seed, "repeat_action_probability": sticky,
              "pooled_with": [str(p) for p in args.pool_with],
              "records": records + earlier, **analyse(records + earlier)}
    write_result(args.out, "cross_backend_eval", result, to_markdown(result))
    return result


if __name__ == "__main__":
    main()
