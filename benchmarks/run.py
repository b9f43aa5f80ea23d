"""The benchmark suite: this project's recipes and their peers, one protocol, one invocation.

    bash .ci/venv python benchmarks/run.py --peer-python .bench/bin/python          # full
    bash .ci/venv python benchmarks/run.py --quick --peer-python .bench/bin/python  # smoke
    bash .ci/venv python benchmarks/run.py --envs CartPole-v1 --libraries trpo,sb3-trpo \\
        --seeds 3 --peer-python tianshou=.ts/bin/python --peer-python .bench/bin/python
    bash .ci/venv python benchmarks/run.py --libraries trpo --quick --ceiling --costs

Every training run is its own process with one torch thread (OMP/MKL too). Runs are
interleaved — for each seed, for each env, every library, the library order rotated by
the seed — so that load on the machine drifts over all libraries alike. Our recipes run
in this interpreter; peers run in ``--peer-python`` (one interpreter for all, or
``KEY=PATH`` per library), which needs the ``bench`` extra; a peer whose package does not
import there, or one of our recipes that does not exist yet, is skipped with a message.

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
from protocol import EVAL_EPISODES, EVAL_INTERVAL, THRESHOLDS  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
DEFAULT_ENVS = ["CartPole-v1", "Acrobot-v1", "Pendulum-v1"]
FRAMES, QUICK_FRAMES = 100_000, 20_000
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

OURS = {  # adding a recipe is one entry
    "trpo": Recipe("torchrl_mirror TRPO", "recipes/trpo/train.py",
                   {**CLASSIC, "CartPole-v1": ("config_fast", ())}),
    "trpo-8envs": Recipe("torchrl_mirror TRPO, config.yaml (8 envs)", "recipes/trpo/train.py",
                         {"CartPole-v1": ("config", ())}),
    "reps": Recipe("torchrl_mirror REPS", "recipes/reps/train.py", CLASSIC),
    "a3c": Recipe("torchrl_mirror A3C (2 Hogwild workers)", "recipes/a3c/train.py",
                  {**CLASSIC, "Pendulum-v1": ("config", ("env.id=Pendulum-v1",))},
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


PEERS = {
    "sb3-trpo": Peer("sb3-contrib TRPO (rl-zoo)", "peers/sb3_trpo.py", "sb3_contrib"),
    "tianshou-trpo": Peer("Tianshou TRPO", "peers/tianshou_trpo.py", "tianshou"),
    "sb3-a2c": Peer("sb3 A2C (rl-zoo)", "peers/sb3_a2c.py", "stable_baselines3"),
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
    args = p.parse_args(argv)
    args.envs = [e for e in args.envs.split(",") if e]
    args.libraries = [lib for lib in args.libraries.split(",") if lib]
    for env in args.envs:
        if env not in THRESHOLDS:
            p.error(f"--envs: {env!r} has no threshold in protocol.py ({sorted(THRESHOLDS)})")
    for lib in args.libraries:
        if lib not in OURS and lib not in PEERS:
            p.error(f"--libraries: unknown {lib!r}; choose from {[*OURS, *PEERS]}")
    args.seeds = list(range(args.seeds if args.seeds else (1 if args.quick else 5)))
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


def command_for(lib: str, env: str, seed: int, frames: int, args, work: Path):
    """(argv, result file) of one training run, or a reason it cannot run."""
    if lib in OURS:
        recipe = OURS[lib]
        if env not in recipe.configs:
            return None, f"{recipe.label} has no config for {env}"
        name, overrides = recipe.configs[env]
        if not (ROOT / recipe.script).parent.joinpath(f"{name}.yaml").exists():
            return None, f"{recipe.label}: no {name}.yaml next to {recipe.script}"
        run_dir = work / f"{lib}_{env}_{seed}"
        common = [c.format(interval=EVAL_INTERVAL, episodes=EVAL_EPISODES)
                  for c in recipe.common]
        argv = [sys.executable, str(ROOT / recipe.script), "--config-name", name,
                f"hydra.run.dir={run_dir}", f"seed={seed}", f"{recipe.budget_key}={frames}",
                *common, *overrides]
        return (argv, run_dir / "summary.json"), None
    peer = PEERS[lib]
    if env not in peer.envs:
        return None, f"{peer.label} has no settings for {env}"
    out = work / f"{lib}_{env}_{seed}.json"
    argv = [peer_python(args, lib), str(HERE / peer.script), "--env", env, "--seed", str(seed),
            "--frames", str(frames), "--interval", str(EVAL_INTERVAL),
            "--episodes", str(EVAL_EPISODES), "--out", str(out)]
    return (argv, out), None


def run_one(lib: str, env: str, seed: int, args, work: Path) -> dict | None:
    cmd, reason = command_for(lib, env, seed, args.frames, args, work)
    label = OURS[lib].label if lib in OURS else PEERS[lib].label
    record = {"library": lib, "label": label, "ours": lib in OURS, "env": env, "seed": seed,
              "budget": args.frames}
    if cmd is None:
        print(f"  skip {label} on {env}: {reason}", flush=True)
        return None
    argv, result = cmd
    start = time.perf_counter()
    try:
        proc = subprocess.run(argv, cwd=ROOT, env=_env(), capture_output=True, text=True,
                              timeout=args.timeout)
        code, err = proc.returncode, proc.stderr
    except subprocess.TimeoutExpired:
        code, err = "timeout", f"over {args.timeout:.0f} s"
    record["process_s"] = time.perf_counter() - start
    if code != 0 or not result.exists():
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
          f"{record['fps']:,.0f} frames/s, {record['process_s']:.0f} s", flush=True)
    return record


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


def main(argv=None) -> dict:
    argv = sys.argv[1:] if argv is None else argv
    args = parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    libs, skipped = available(args)
    for message in skipped:
        print(f"skipped: {message}", flush=True)
    runs_path, evals_path = args.out / "runs.jsonl", args.out / "evals.jsonl"
    runs_path.write_text("")
    evals_path.write_text("")
    peer_versions: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            order = libs[seed % len(libs):] + libs[:seed % len(libs)] if libs else []
            for env in args.envs:
                print(f"seed {seed}, {env}", flush=True)
                for lib in order:
                    record = run_one(lib, env, seed, args, Path(tmp))
                    if record is None:
                        continue
                    if not record["ours"] and record.get("versions"):
                        peer_versions[record["label"]] = record["versions"]
                    with open(runs_path, "a") as f:
                        f.write(json.dumps(record) + "\n")
                    with open(evals_path, "a") as f:
                        for frame, ret in record.get("eval_curve", []):
                            f.write(json.dumps({"library": lib, "env": env, "seed": seed,
                                                "frames": frame, "eval_return": ret}) + "\n")
    meta = {"date": str(date.today()), "command": public_command(list(argv)),
            "machine": machine(), "versions": our_versions(), "peer_versions": peer_versions,
            "seeds": args.seeds, "frames": args.frames, "envs": args.envs,
            "libraries": libs, "skipped": skipped, "extras": side_scripts(args)}
    body = report.render(args.out, meta, args.docs)
    print(body)
    return meta


if __name__ == "__main__":
    main()
