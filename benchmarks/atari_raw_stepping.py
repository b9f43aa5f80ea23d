"""Raw Breakout stepping: ale-py's ``AtariVectorEnv`` against envpool, same settings and
threads, no TorchRL and no policy (random actions).

    bash .ci/venv python benchmarks/atari_raw_stepping.py --envpool-python ENVPOOL_PYTHON
    bash .ci/venv python benchmarks/atari_raw_stepping.py --threads 1 --rounds 1 --seconds 2

The native Atari backend (``env.backend=ale_vector``, ``torchrl_mirror/envs/ale_vector.py``)
is built on ``AtariVectorEnv``; envpool (under TorchRL's ``MultiThreadedEnv``) is the
other C++ vector env a TorchRL user would reach for. This measures the ceiling each
sets: ``--envs`` copies of Breakout, v5's frame skip 4 and sticky actions 0.25, no no-op
starts, no FIRE on reset, no reward clipping, one 64×64 grayscale frame per step, the
minimal action set, 108,000 emulator frames per episode at most, stepped with uniform random
actions for ``--seconds`` per measurement, for each emulator thread count in ``--threads``.
envpool has no switch for max-pooling the last two frames (v5: none; ``AtariVectorEnv``
is given ``maxpool=False``), so its settings are v5's except that one, and the keys of
its Atari config are recorded in the result.

``AtariVectorEnv`` gets the backend's own ``v5_vector_settings``. envpool is not a
dependency of this project (about 1 GB with its MuJoCo assets): give a Python that has it
with ``--envpool-python`` (``python -m venv V && V/bin/pip install envpool``), or leave it
out and only ``AtariVectorEnv`` is measured. Every measurement is
a fresh process; within a round the two backends alternate order, so a shared machine's
drift cancels in the paired ratio envpool ÷ AtariVectorEnv of each round, and the ratio
reported is the median over rounds. Writes ``atari_raw_stepping.{json,md}`` into ``--out``
(default benchmarks/results). Reported, never asserted.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

BACKENDS = ("ale_vector", "envpool")
FRAME_SKIP, STICKY, SIZE = 4, 0.25, 64  # v5's, and the report's frames


def make_backend(backend: str, envs: int, threads: int):
    """The vector env of ``backend`` with the module docstring's settings (numpy in and
    out), and the settings its library reports."""
    if backend == "ale_vector":
        from ale_py.vector_env import AtariVectorEnv

        from torchrl_mirror.envs.ale_vector import v5_vector_settings

        settings = v5_vector_settings(FRAME_SKIP, STICKY, SIZE)  # the backend's own
        env = AtariVectorEnv("breakout", envs, num_threads=threads, **settings)
        env.reset(seed=0)
        return env, settings
    import envpool

    settings = {"frame_skip": FRAME_SKIP, "repeat_action_probability": STICKY,
                "noop_max": 1,  # envpool's "no no-op starts" (it draws from [0, noop_max))
                "use_fire_reset": False, "reward_clip": False, "episodic_life": False,
                "stack_num": 1, "full_action_space": False, "max_episode_steps": 27_000,
                "gray_scale": True, "img_height": SIZE, "img_width": SIZE}
    env = envpool.make_gymnasium("Breakout-v5", num_envs=envs, batch_size=envs,
                                 num_threads=threads, seed=0, **settings)
    env.reset()
    spec = envpool.make_spec("Breakout-v5").config
    return env, {**settings, "envpool_version": envpool.__version__,
                 "envpool_config_keys": list(spec._fields)}


def steps_per_second(backend: str, envs: int, threads: int, seconds: float) -> dict:
    """Agent steps per second (all copies) of ``backend`` after a 50-step warm-up."""
    import numpy as np

    env, settings = make_backend(backend, envs, threads)
    rng = np.random.default_rng(0)
    for _ in range(50):
        env.step(rng.integers(0, 4, envs))
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        env.step(rng.integers(0, 4, envs))
        steps += envs
    return {"steps_per_s": steps / (time.perf_counter() - start), "settings": settings}


def measure(python: str, backend: str, envs: int, threads: int, seconds: float) -> dict:
    """One measurement in a new ``python`` process (this file in worker mode)."""
    proc = subprocess.run([python, __file__, "--worker", backend, "--envs", str(envs),
                           "--threads", str(threads), "--seconds", str(seconds)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{backend} with {python}: {proc.stderr.strip()[-1500:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def shown_arguments(argv: list[str]) -> list[str]:
    """``argv`` with the envpool interpreter's path (a path of this machine) replaced by
    ``<envpool python>``."""
    shown = []
    for i, a in enumerate(argv):
        if i and argv[i - 1] == "--envpool-python":
            shown.append("<envpool python>")
        elif a.startswith("--envpool-python="):
            shown.append("--envpool-python=<envpool python>")
        else:
            shown.append(a)
    return shown


def to_markdown(result: dict) -> str:
    lines = [
        "# Raw Breakout stepping: AtariVectorEnv against envpool\n",
        f"`{result['command']}` on {result['date']}, commit {result['commit']}, "
        f"{result['machine']}; {result['envs']} copies, random actions, "
        f"{result['seconds']} s per measurement, {result['rounds']} rounds "
        "(each measurement a new process, the backends' order alternating).\n",
        "| emulator threads | AtariVectorEnv steps/s | envpool steps/s | envpool ÷ "
        "AtariVectorEnv (median of paired rounds) |",
        "|---|---|---|---|",
    ]
    for row in result["rows"]:
        envpool = row.get("envpool")
        lines.append(
            f"| {row['threads']} | {row['ale_vector']:,.0f} | "
            + (f"{envpool:,.0f} | {row['ratio']:.2f} |" if envpool else "not measured | — |"))
    if result.get("envpool_config_keys"):
        lines.append("\nenvpool's Atari settings: "
                     + ", ".join(f"`{k}`" for k in result["envpool_config_keys"])
                     + " (no max-pooling switch).")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", default="1,2", help="emulator thread counts, comma-separated")
    parser.add_argument("--envs", type=int, default=8, help="copies (config_atari's 8)")
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--envpool-python", default=None,
                        help="a Python interpreter that has envpool (default: not measured)")
    parser.add_argument("--worker", choices=BACKENDS, help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    try:
        threads = [int(t) for t in args.threads.split(",")]
    except ValueError:
        parser.error(f"--threads: comma-separated integers, got {args.threads!r}")
    if args.worker:  # one measurement, printed as one JSON line
        print(json.dumps(steps_per_second(args.worker, args.envs, threads[0], args.seconds)))
        return {}
    if args.rounds < 1 or args.envs < 1 or args.seconds <= 0 or min(threads) < 1:
        parser.error("--rounds, --envs and --threads must be ≥ 1 and --seconds > 0")
    if args.envpool_python and not Path(args.envpool_python).exists():
        parser.error(f"--envpool-python: no such file {args.envpool_python!r}")

    sys.path.insert(0, str(Path(__file__).parent))
    import platform
    from datetime import date

    from protocol import recorded_command, write_result
    from run import git_commit

    pythons = {"ale_vector": sys.executable}
    if args.envpool_python:
        pythons["envpool"] = args.envpool_python
    stamp = git_commit(args.out)
    rows, keys = [], None
    for t in threads:
        rates: dict[str, list[float]] = {b: [] for b in pythons}
        for r in range(args.rounds):
            order = list(pythons) if r % 2 == 0 else list(reversed(pythons))
            for backend in order:
                m = measure(pythons[backend], backend, args.envs, t, args.seconds)
                rates[backend].append(m["steps_per_s"])
                keys = m["settings"].get("envpool_config_keys", keys)
                print(f"threads {t}, round {r}: {backend} {m['steps_per_s']:,.0f} steps/s",
                      flush=True)
        row = {"threads": t, "rounds": rates,
               **{b: statistics.median(v) for b, v in rates.items()}}
        if "envpool" in rates:
            row["ratio"] = statistics.median(
                e / a for e, a in zip(rates["envpool"], rates["ale_vector"], strict=True))
        rows.append(row)
    result = {"commit": stamp, "date": str(date.today()),
              "machine": f"{platform.processor() or platform.machine()}, "
                         f"{len(__import__('os').sched_getaffinity(0))} cores",
              "command": recorded_command("atari_raw_stepping.py", shown_arguments(
                  sys.argv[1:] if argv is None else argv)),
              "envs": args.envs, "seconds": args.seconds, "rounds": args.rounds,
              "rows": rows, "envpool_config_keys": keys}
    if (now := git_commit(args.out)) != stamp:
        result["note"] = f"HEAD moved during the runs (now {now})"
    write_result(args.out, "atari_raw_stepping", result, to_markdown(result))
    return result


if __name__ == "__main__":
    main()
