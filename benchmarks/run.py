"""The benchmark suite: this project's recipes and their peers, one protocol, one invocation.

    bash .ci/venv python benchmarks/run.py --peer-python .bench/bin/python          # full
    bash .ci/venv python benchmarks/run.py --quick --peer-python .bench/bin/python  # smoke
    bash .ci/venv python benchmarks/run.py --envs CartPole-v1 --libraries trpo,sb3-trpo \\
        --seeds 3 --peer-python tianshou=.ts/bin/python --peer-python .bench/bin/python
    bash .ci/venv python benchmarks/run.py --libraries trpo --quick --ceiling --costs

Every run has one torch thread (OMP/MKL too). For each env and each seed, every library
runs that seed before any library runs the next (``--order seed``, the default since
2026-12-21), the library order rotated from seed to seed and env to env, so that load on
the machine, which drifts over minutes on a shared host, falls on the libraries alike;
``--order library`` runs all of one library's seeds before the next library (the order
before). Our recipes run as Hydra multiruns (``train.py -m seed=... hydra/launcher=basic``,
one per seed, or one over all seeds with ``--order library``): the basic launcher runs one
job at a time, so no two runs share the cores and frames/s stay comparable with the
peers'. ``--launcher joblib`` or ``ray`` runs the seeds in parallel instead (library
order), for returns only: the report then says that its frames/s and wall times are not
comparable. Our
recipes run in this interpreter; peers run one process per seed in ``--peer-python`` (one
interpreter for all, or ``KEY=PATH`` per library), which needs the ``bench`` extra; a peer
whose package does not import there, or one of our recipes that does not exist yet, is
skipped with a message.

Writes into ``--out`` (default benchmarks/results/suite, or benchmarks/results/quick with
--quick): ``runs.jsonl`` (one line per run, appended as each run ends), ``evals.jsonl``
(one line per evaluation), ``suite.md`` (tables with ratios), ``curves_<env>.png`` and
``meta.json``; then rewrites the generated section of docs/benchmarks.md (not with
--quick unless --docs is given). ``--ceiling`` adds benchmarks/collection_ceiling.py,
``--costs`` re-runs the cost scripts (exact_step_cost.py, trust_region_cost.py,
frame_resize_cost.py).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from datetime import date
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import report  # noqa: E402
from protocol import EVAL_EPISODES, EVAL_INTERVAL, EVAL_SEEDING, THRESHOLDS  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
DEFAULT_ENVS = ["CartPole-v1", "Acrobot-v1", "Pendulum-v1"]
FRAMES, QUICK_FRAMES = 100_000, 20_000
LAUNCHERS = ("basic", "joblib", "ray")
ORDERS = ("seed", "library")
THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


@dataclass(frozen=True)
class Recipe:
    """One of our algorithms: a recipe script and, per env, its config name and overrides.
    The protocol's settings are passed as Hydra overrides (``common``)."""

    label: str
    script: str
    configs: dict[str, tuple[str, tuple[str, ...]]]
    common: tuple[str, ...] = ("eval.interval_frames={interval}", "eval.episodes={episodes}",
                               "threads=1", "logger.backend=none", "checkpoint.interval=0")
    budget_key: str = "collector.total_frames"


CLASSIC = {"CartPole-v1": ("config", ()), "Acrobot-v1": ("config", ("env.id=Acrobot-v1",)),
           "Pendulum-v1": ("config_pendulum", ())}

MDPO = {"CartPole-v1": ("config", ()), "Acrobot-v1": ("config_acrobot", ()),
        "Pendulum-v1": ("config_pendulum", ())}

OURS = {  # adding a recipe is one entry
    "trpo": Recipe("torchrl_mirror TRPO", "recipes/trpo/train.py",
                   {**CLASSIC, "Acrobot-v1": ("config_acrobot", ())}),  # CartPole: 128 envs
    "trpo-8envs": Recipe("torchrl_mirror TRPO, config_sample_efficient (8 envs)",
                         "recipes/trpo/train.py",
                         {"CartPole-v1": ("config_sample_efficient", ())}),
    "reps": Recipe("torchrl_mirror REPS", "recipes/reps/train.py",
                   {**CLASSIC, "Acrobot-v1": ("config_acrobot", ())}),  # advantage form
    # each MDPO entry names its direction, so a result file means the same whatever the
    # recipe's default (forward since 2026-12-21, reverse before)
    "mdpo": Recipe("torchrl_mirror MDPO (reverse KL)", "recipes/mdpo/train.py",
                   {env: (name, ("loss.kl_direction=reverse",))
                    for env, (name, _) in MDPO.items()}),
    "mdpo-forward": Recipe("torchrl_mirror MDPO (forward KL)", "recipes/mdpo/train.py",
                           {env: (name, ("loss.kl_direction=forward",))
                            for env, (name, _) in MDPO.items()}),
    "a3c": Recipe("torchrl_mirror A3C (2 Hogwild workers)", "recipes/a3c/train.py",
                  {**CLASSIC, "Acrobot-v1": ("config", ("env=acrobot",)),
                   "Pendulum-v1": ("config", ("env.id=Pendulum-v1",))},
                  common=("eval.interval_frames={interval}", "eval.episodes={episodes}",
                          "threads=1", "logger.backend=none", "checkpoint.interval_frames=0")),
}


@dataclass(frozen=True)
class Peer:
    """A peer: a script in benchmarks/peers/ and the module that must import to run it."""

    label: str
    script: str
    module: str
    envs: tuple[str, ...] = field(default=tuple(DEFAULT_ENVS))
    ours_interpreter: bool = False  # runs in this project's interpreter, not --peer-python


PEERS = {
    "sb3-trpo": Peer("sb3-contrib TRPO (rl-zoo)", "peers/sb3_trpo.py", "sb3_contrib"),
    "tianshou-trpo": Peer("Tianshou TRPO", "peers/tianshou_trpo.py", "tianshou"),
    "sb3-a2c": Peer("sb3 A2C (rl-zoo)", "peers/sb3_a2c.py", "stable_baselines3"),
    "sb3-ppo": Peer("sb3 PPO (rl-zoo)", "peers/sb3_ppo.py", "stable_baselines3"),
    "torchrl-ppo": Peer("TorchRL PPO (ClipPPOLoss, MDPO's settings)", "peers/torchrl_ppo.py",
                        "torchrl", ours_interpreter=True),
}


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.splitlines()[1:]))
    p.add_argument("--envs", default=",".join(DEFAULT_ENVS),
                   help=f"comma-separated, from {sorted(THRESHOLDS)}")
    p.add_argument("--libraries", default=",".join([*OURS, *PEERS]),
                   help=f"comma-separated, from {[*OURS, *PEERS]}")
    p.add_argument("--seeds", type=int, default=None, help="number of seeds (5; 1 with --quick)")
    p.add_argument("--first-seed", type=int, default=0,
                   help="seeds are FIRST..FIRST+N-1 (e.g. 5 for held-out seeds 5-9)")
    p.add_argument("--frames", type=int, default=None,
                   help=f"frame budget per run ({FRAMES:,}; {QUICK_FRAMES:,} with --quick)")
    p.add_argument("--quick", action="store_true", help="smoke check: 1 seed, fewer frames")
    p.add_argument("--peer-python", action="append", default=[], metavar="[KEY=]PATH",
                   help="interpreter with the bench extra; KEY=PATH for one peer only")
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--docs", type=Path, default=None,
                   help="markdown file whose generated section to rewrite "
                        "(default docs/benchmarks.md, none with --quick)")
    p.add_argument("--no-docs", action="store_true")
    p.add_argument("--ceiling", action="store_true", help="also run collection_ceiling.py")
    p.add_argument("--costs", action="store_true", help="also re-run the cost scripts")
    p.add_argument("--timeout", type=float, default=3600, help="seconds per training run")
    p.add_argument("--launcher", choices=LAUNCHERS, default="basic",
                   help="Hydra launcher of our recipes' multiruns: basic (one job at a time, "
                        "the default: frames/s comparable) | joblib | ray (returns only)")
    p.add_argument("--order", choices=ORDERS, default=None,
                   help="seed: every library runs a seed before the next seed (the default "
                        "with the basic launcher) | library: all seeds of one library, then "
                        "the next (the only order with joblib or ray)")
    args = p.parse_args(argv)
    args.envs = [e for e in args.envs.split(",") if e]
    args.libraries = [lib for lib in args.libraries.split(",") if lib]
    for env in args.envs:
        if env not in THRESHOLDS:
            p.error(f"--envs: {env!r} has no threshold in protocol.py ({sorted(THRESHOLDS)})")
    for lib in args.libraries:
        if lib not in OURS and lib not in PEERS:
            p.error(f"--libraries: unknown {lib!r}; choose from {[*OURS, *PEERS]}")
    if args.order == "seed" and args.launcher != "basic":
        p.error(f"--order seed runs one seed at a time; --launcher {args.launcher} runs seeds "
                "in parallel: use --order library")
    args.order = args.order or ("seed" if args.launcher == "basic" else "library")
    count = args.seeds if args.seeds else (1 if args.quick else 5)
    args.seeds = list(range(args.first_seed, args.first_seed + count))
    args.frames = args.frames or (QUICK_FRAMES if args.quick else FRAMES)
    args.out = args.out or HERE / "results" / ("quick" if args.quick else "suite")
    if args.no_docs:
        args.docs = None
    elif args.docs is None and not args.quick:
        args.docs = ROOT / "docs" / "benchmarks.md"
    args.peer_pythons = {}
    for item in args.peer_python:
        key, _, path = item.rpartition("=") if "=" in item else ("", "", item)
        if key and key not in PEERS:
            p.error(f"--peer-python: unknown peer {key!r}; choose from {list(PEERS)}")
        args.peer_pythons[key or "*"] = path
    return args


def peer_python(args, key: str) -> str:
    if PEERS[key].ours_interpreter:
        return args.peer_pythons.get(key) or sys.executable
    return args.peer_pythons.get(key) or args.peer_pythons.get("*") or sys.executable


def _env() -> dict:
    return {**os.environ, **THREAD_ENV, "PYTHONWARNINGS": "ignore"}


def available(args) -> tuple[list[str], list[str]]:
    """The libraries that can run here, and a message for each that cannot."""
    ok, skipped = [], []
    for lib in args.libraries:
        if lib in OURS:
            script = ROOT / OURS[lib].script
            if not script.exists():
                skipped.append(f"{OURS[lib].label}: {OURS[lib].script} does not exist yet")
                continue
        else:
            peer, python = PEERS[lib], peer_python(args, lib)
            probe = subprocess.run([python, "-c", f"import {peer.module}"], env=_env(),
                                   capture_output=True, text=True)
            if probe.returncode != 0:
                skipped.append(
                    f"{peer.label}: `import {peer.module}` fails in the peer interpreter; "
                    "create it as docs/benchmarks.md says and pass --peer-python")
                continue
        ok.append(lib)
    return ok, skipped


def sweep_for(lib: str, env: str, args, work: Path, seeds: list[int]):
    """(argv, {seed: summary file}) of the Hydra multirun of one of our recipes over
    ``seeds`` on one env, or a reason it cannot run."""
    recipe = OURS[lib]
    if env not in recipe.configs:
        return None, f"{recipe.label} has no config for {env}"
    name, overrides = recipe.configs[env]
    if not (ROOT / recipe.script).parent.joinpath(f"{name}.yaml").exists():
        return None, f"{recipe.label}: no {name}.yaml next to {recipe.script}"
    sweep = work / f"{lib}_{env}"
    common = [c.format(interval=EVAL_INTERVAL, episodes=EVAL_EPISODES) for c in recipe.common]
    argv = [sys.executable, str(ROOT / recipe.script), "--config-name", name, "--multirun",
            f"hydra/launcher={args.launcher}", f"hydra.sweep.dir={sweep}",
            "hydra.sweep.subdir=${seed}", f"seed={','.join(str(s) for s in seeds)}",
            f"{recipe.budget_key}={args.frames}", *common, *overrides]
    return (argv, {seed: sweep / str(seed) / "summary.json" for seed in seeds}), None


def peer_command(lib: str, env: str, seed: int, args, work: Path):
    """(argv, result file) of one peer training run, or a reason it cannot run."""
    peer = PEERS[lib]
    if env not in peer.envs:
        return None, f"{peer.label} has no settings for {env}"
    out = work / f"{lib}_{env}_{seed}.json"
    argv = [peer_python(args, lib), str(HERE / peer.script), "--env", env, "--seed", str(seed),
            "--frames", str(args.frames), "--interval", str(EVAL_INTERVAL),
            "--episodes", str(EVAL_EPISODES), "--out", str(out)]
    return (argv, out), None


def _label(lib: str) -> str:
    return OURS[lib].label if lib in OURS else PEERS[lib].label


def _execute(argv: list[str], timeout: float) -> tuple[object, str, float]:
    """Run one process: (exit status or "timeout", stderr, seconds)."""
    start = time.perf_counter()
    try:
        proc = subprocess.run(argv, cwd=ROOT, env=_env(), capture_output=True, text=True,
                              timeout=timeout)
        code, err = proc.returncode, proc.stderr
    except subprocess.TimeoutExpired:
        code, err = "timeout", f"over {timeout:.0f} s"
    return code, err, time.perf_counter() - start


def _record(lib: str, env: str, seed: int, args, result: Path, code, err: str,
            process_s: float) -> dict:
    """The runs.jsonl line of one run from its result file (or its failure)."""
    label = _label(lib)
    record = {"library": lib, "label": label, "ours": lib in OURS, "env": env, "seed": seed,
              "budget": args.frames, "process_s": process_s}
    if not result.exists():
        tail = " ".join(line.strip() for line in err.strip().splitlines()[-3:])[-400:]
        record.update(status=f"failed (exit {code})", error=tail)
        print(f"  FAILED {label} on {env}, seed {seed}: {tail}", flush=True)
        return record
    summary = json.loads(result.read_text())
    record.update(status="ok", algorithm=summary["algorithm"], frames=summary["frames"],
                  wall_s=summary["wall_s"], fps=summary["fps"],
                  final_eval_return=summary["final_eval_return"],
                  best_eval_return=summary["best_eval_return"],
                  eval_curve=[[int(f), float(r)] for f, r in summary["eval_curve"]],
                  versions=summary.get("versions"))
    print(f"  {label} on {env}, seed {seed}: final {record['final_eval_return']:.1f}, "
          f"{record['fps']:,.0f} frames/s", flush=True)
    return record


def run_library(lib: str, env: str, args, work: Path, seeds: list[int]) -> list[dict]:
    """``seeds`` of one library on one env: our recipes as one Hydra multirun (a job
    whose summary is missing failed; the multirun's stderr says why), peers one process
    per seed. ``process_s`` is the multirun's time over its seeds for ours."""
    if lib in OURS:
        cmd, reason = sweep_for(lib, env, args, work, seeds)
        if cmd is None:
            print(f"  skip {_label(lib)} on {env}: {reason}", flush=True)
            return []
        argv, results = cmd
        code, err, seconds = _execute(argv, args.timeout * len(seeds))
        return [_record(lib, env, seed, args, results[seed], code, err,
                        seconds / len(seeds)) for seed in seeds]
    records = []
    for seed in seeds:
        cmd, reason = peer_command(lib, env, seed, args, work)
        if cmd is None:
            print(f"  skip {_label(lib)} on {env}: {reason}", flush=True)
            return []
        argv, result = cmd
        code, err, seconds = _execute(argv, args.timeout)
        records.append(_record(lib, env, seed, args, result if code == 0 else work / "-",
                               code, err, seconds))
    return records


def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(),
            "system": f"{platform.system()} {platform.release()}, python "
                      f"{platform.python_version()}"}


#: where a file git does not track yet would run without being in the stamped commit
CODE_PATHS = ("torchrl_mirror", "recipes", "benchmarks", ":(exclude)benchmarks/results")


def git_commit(results: Path | None = None) -> str:
    """The commit checked out now, or "unknown". ``-dirty`` when tracked files had changes
    (those under the suite's own ``results`` folder aside) or when the code the runs
    import has files git does not track (``CODE_PATHS``: a new module not yet added
    would otherwise run under a commit that lacks it)."""
    exclude = []
    if results is not None and Path(results).resolve().is_relative_to(ROOT):
        exclude = [f":(exclude){Path(results).resolve().relative_to(ROOT)}"]
    try:
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=ROOT,
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no",
                                "--", ".", *exclude],
                               cwd=ROOT, capture_output=True, text=True).stdout.strip()
        untracked = subprocess.run(["git", "ls-files", "--others", "--exclude-standard",
                                    "--", *CODE_PATHS],
                                   cwd=ROOT, capture_output=True, text=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    code = [f for f in untracked if f.endswith((".py", ".yaml", ".yml", ".toml"))]
    return head + ("-dirty" if dirty or code else "")


def our_versions() -> dict:
    out = {}
    for name in ("torchrl-mirror", "torchrl", "tensordict", "torch", "gymnasium", "ale-py"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def public_command(argv: list[str]) -> str:
    """The command as a user would type it, with no path of this machine in it."""
    shown, skip = [], False
    for i, a in enumerate(argv):
        if skip:
            skip = False
            continue
        if a == "--peer-python" and i + 1 < len(argv):
            key = argv[i + 1].split("=", 1)[0] + "=" if "=" in argv[i + 1] else ""
            shown += [a, f"{key}<peer python>"]
            skip = True
        elif a.startswith("--peer-python="):
            shown.append("--peer-python=<peer python>")
        elif a.startswith(("--out", "--docs")) or (i and argv[i - 1] in ("--out", "--docs")):
            continue
        else:
            shown.append(a)
    return "bash .ci/venv python benchmarks/run.py " + " ".join(shlex.quote(a) for a in shown)


def side_scripts(args) -> list[str]:
    """Run the collection ceiling / cost scripts if asked; the saved results to include."""
    results = HERE / "results"
    if args.costs:
        for script in ("exact_step_cost.py", "trust_region_cost.py", "frame_resize_cost.py"):
            print(f"cost script {script}", flush=True)
            subprocess.run([sys.executable, str(HERE / script)], cwd=ROOT, env=_env(),
                           check=True)
    ceiling = results / "collection_ceiling.md"
    if args.ceiling:
        print("collection ceiling", flush=True)
        argv = [sys.executable, str(HERE / "collection_ceiling.py"), "--out", str(args.out)]
        if args.quick:
            argv.append("--quick")
        subprocess.run(argv, cwd=ROOT, env=_env(), check=True)
        ceiling = args.out / "collection_ceiling.md"
    extras = [ceiling, results / "frame_resize_cost.md", results / "trust_region_cost.md",
              results / "exact_step_cost.md"]
    # relative to the repository where possible, so meta.json names no path of this machine
    return [str(p.resolve().relative_to(ROOT)) if p.resolve().is_relative_to(ROOT) else str(p)
            for p in extras if p.exists()]


def _rotated(items: list, k: int) -> list:
    return items[k % len(items):] + items[:k % len(items)] if items else []


def schedule(libs: list[str], seeds: list[int], env_index: int,
             order: str) -> list[tuple[str, list[int]]]:
    """The (library, seeds) jobs of one env, in the order they run: with ``order="seed"``
    each seed's libraries, rotated by one from seed to seed and by the env's index from env
    to env; with ``"library"`` all seeds of each library, rotated by the env's index.

    Example:
        >>> schedule(["a", "b"], [5, 6], 0, "seed")
        [('a', [5]), ('b', [5]), ('b', [6]), ('a', [6])]
        >>> schedule(["a", "b"], [5, 6], 1, "library")
        [('b', [5, 6]), ('a', [5, 6])]
    """
    libs = _rotated(libs, env_index)
    if order == "library":
        return [(lib, list(seeds)) for lib in libs]
    return [(lib, [seed]) for j, seed in enumerate(seeds) for lib in _rotated(libs, j)]


def main(argv=None) -> dict:
    argv = sys.argv[1:] if argv is None else argv
    args = parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    libs, skipped = available(args)
    for message in skipped:
        print(f"skipped: {message}", flush=True)
    runs_path, evals_path = args.out / "runs.jsonl", args.out / "evals.jsonl"
    commit = git_commit(args.out)  # what the runs run: the tree as they start
    runs_path.write_text("")
    evals_path.write_text("")
    peer_versions: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for i, env in enumerate(args.envs):
            print(f"{env}: seeds {args.seeds}", flush=True)
            for lib, seeds in schedule(libs, args.seeds, i, args.order):
                for record in run_library(lib, env, args, Path(tmp), seeds):
                    if not record["ours"] and record.get("versions"):
                        peer_versions[record["label"]] = record["versions"]
                    with open(runs_path, "a") as f:
                        f.write(json.dumps(record) + "\n")
                    with open(evals_path, "a") as f:
                        for frame, ret in record.get("eval_curve", []):
                            f.write(json.dumps({"library": lib, "env": env,
                                                "seed": record["seed"], "frames": frame,
                                                "eval_return": ret}) + "\n")
    at_end = git_commit(args.out)
    if at_end != commit:  # the tree changed while the suite ran: say so
        commit += f" (at the end: {at_end})"
    meta = {"date": str(date.today()), "commit": commit,
            "command": public_command(list(argv)),
            "machine": machine(), "versions": our_versions(), "peer_versions": peer_versions,
            "seeds": args.seeds, "frames": args.frames, "envs": args.envs,
            "eval_seeding": EVAL_SEEDING,
            "libraries": libs, "launcher": args.launcher, "order": args.order,
            "skipped": skipped,
            "extras": side_scripts(args)}
    body = report.render(args.out, meta, args.docs)
    print(body)
    return meta


if __name__ == "__main__":
    main()
