"""The collection ceiling: raw gymnasium vector-env steps/s against the recipe's pipeline.

    bash .ci/venv python benchmarks/collection_ceiling.py            # CartPole-v1, Breakout
    bash .ci/venv python benchmarks/collection_ceiling.py --quick    # fewer frames, 1 repeat

For each case, with the TRPO recipe's own settings (``config_sample_efficient.yaml``, 8
copies, and ``config_fast.yaml``, 128, the default, for CartPole-v1;
``config_atari.yaml`` for ALE/Breakout-v5: ``env.num_envs`` copies,
``collector.frames_per_batch``, the policy of ``model``), one torch thread:

- raw: a gymnasium ``SyncVectorEnv`` of ``num_envs`` copies stepped with random actions
  (Breakout: v5's frame skip 4 and sticky actions, and the same ALE frames the pipeline
  asks for: 210×160 grayscale by default, RGB with ``env.grayscale=transform``; when
  they differ, gymnasium's default RGB frames are measured too, as a second baseline);
  with ``env.backend=ale_vector``, ale-py's ``AtariVectorEnv`` with the settings and the
  emulator threads the backend gives it (v5's semantics, 64×64 grayscale in C++), the
  real limit of that backend; with ``collector.interleave=G`` the threads one group gets
  (the groups step in turn), and beside it, as a second and stricter baseline, one env
  with all G groups' threads;
- pipeline: ``torchrl_mirror.envs.make_env`` (SyncVectorEnv with DISABLED autoreset in
  TorchRL's GymWrapper; Breakout with the report's 64×64 grayscale frames, grayscale by the
  emulator as the recipe does, and by TorchRL's GrayScale on RGB frames with
  ``env.grayscale=transform``; ``torchrl_mirror/envs/atari.py``) under
  ``torchrl.collectors.Collector`` with the recipe's actor, as recipes/trpo/train.py
  builds it (with ``collector.interleave=G``: G env groups under
  ``torchrl_mirror.training.InterleavedCollector``, as the recipe builds them);
- pipeline, random policy: the same collector with no policy (TorchRL's random policy),
  which separates the env side's cost from the policy's.

The ratio pipeline ÷ raw (the raw env stepping the pipeline's own ALE frames, the stricter
baseline) is reported against the targets (≥ 30% on CartPole-v1, ≥ 70% on Breakout).
Each repeat builds all four anew and takes ``--batches`` rounds; a round times one chunk of
each in turn (a pipeline batch, and as many raw steps), and each ratio pairs the chunks of
one round, seconds apart, so that drift in a shared machine's load between rounds cancels.
The ratio reported is the median of the paired ratios over all rounds (the ratio of the
median rates is kept beside it); each rate is the median over the rounds. The first batch
of each collector is a warm-up and not timed. About 2 minutes for CartPole and 5 per
Breakout case at 3 repeats on a quiet machine (30 s with --quick). Writes
collection_ceiling.{json,md} into --out (default benchmarks/results). Reported, never
asserted.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import time
from datetime import date
from pathlib import Path

import ale_py
import gymnasium as gym
import torch
from hydra import compose, initialize_config_dir
from torchrl.collectors import Collector
from torchrl.envs.utils import RandomPolicy

from torchrl_mirror.envs import make_env
from torchrl_mirror.envs.ale_vector import emulator_threads
from torchrl_mirror.envs.atari import V5_FRAME_SKIP, V5_STICKY_ACTIONS, atari_make_kwargs
from torchrl_mirror.models import make_actor
from torchrl_mirror.training import InterleavedCollector, env_options, make_env_groups

sys.path.insert(0, str(Path(__file__).parent))
from protocol import bootstrap_ci, recorded_command, write_result  # noqa: E402
from run import git_commit, machine  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CASES = [  # (env id, recipe config, overrides, target ratio)
    ("CartPole-v1", "config_sample_efficient", (), 0.30),  # 8 envs (the default until 12-17)
    ("CartPole-v1", "config_fast", (), 0.30),  # 128 envs: the default CartPole settings
    # Breakout: env=breakout (the gymnasium backend) pinned, so each case names its backend
    # (config_atari itself has been env=breakout_native since 2026-12-22)
    ("ALE/Breakout-v5", "config_atari", ("env=breakout", "env.grayscale=transform"), 0.70),
    ("ALE/Breakout-v5", "config_atari", ("env=breakout",), 0.70),
    ("ALE/Breakout-v5", "config_atari", ("env=breakout", "env.backend=ale_vector"), 0.70),
    ("ALE/Breakout-v5", "config_atari",
     ("env=breakout", "env.backend=ale_vector", "collector.interleave=2"), 0.70),
]
ENV_IDS = sorted({case[0] for case in CASES})


def recipe_config(name: str, overrides=()):
    with initialize_config_dir(config_dir=str(ROOT / "recipes" / "trpo"), version_base=None):
        return compose(config_name=name, overrides=list(overrides))


class RawStream:
    """A plain gymnasium SyncVectorEnv (autoreset as gymnasium's) of ``num_envs`` copies of
    ``gym.make(env_id, **make_kwargs)``, stepped in chunks with random actions."""

    def __init__(self, env_id: str, num_envs: int, seed: int, make_kwargs: dict):
        gym.register_envs(ale_py)
        self.num_envs = num_envs
        self.vec = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **make_kwargs)]
                                            * num_envs)
        self.vec.reset(seed=seed)
        self.vec.action_space.seed(seed)
        self.actions = [self.vec.action_space.sample() for _ in range(64)]
        self.i = 0
        self.chunk(8 * num_envs)  # warm-up

    def chunk(self, steps: int) -> float:
        """Steps/s over the next ``steps`` (whole vector steps, at least one)."""
        n = max(1, steps // self.num_envs)
        start = time.perf_counter()
        for _ in range(n):
            self.vec.step(self.actions[self.i % 64])
            self.i += 1
        return n * self.num_envs / (time.perf_counter() - start)

    def close(self) -> None:
        self.vec.close()


class RawVectorStream(RawStream):
    """ale-py's ``AtariVectorEnv`` of ``num_envs`` copies with the settings and the thread
    count ``make_env(backend="ale_vector")`` gives it, stepped in chunks with random
    actions: the ceiling of the ``ale_vector`` backend."""

    def __init__(self, env_id: str, num_envs: int, seed: int, threads: int):
        from ale_py.vector_env import AtariVectorEnv

        from torchrl_mirror.envs.ale_vector import ale_game, v5_vector_settings

        self.num_envs = num_envs
        self.vec = AtariVectorEnv(ale_game(env_id), num_envs,
                                  num_threads=emulator_threads(threads, num_envs),
                                  **v5_vector_settings(V5_FRAME_SKIP, V5_STICKY_ACTIONS, 64))
        self.vec.reset(seed=seed)
        self.vec.action_space.seed(seed)
        self.actions = [self.vec.action_space.sample() for _ in range(64)]
        self.i = 0
        self.chunk(8 * num_envs)  # warm-up


class PipelineStream:
    """``make_env`` + ``Collector`` as the TRPO recipe builds them (the recipe's actor, or
    TorchRL's random policy with ``with_policy=False``), one batch per chunk; the first
    batch is a warm-up."""

    def __init__(self, cfg, with_policy: bool, seed: int, batches: int):
        groups = make_env_groups(make_env, cfg.env.id, cfg.env.num_envs,
                                 groups=cfg.collector.get("interleave", 1), seed=seed,
                                 **env_options(cfg))
        env = groups[0]
        actor = None
        if with_policy:
            obs_dim = env.observation_spec["observation"].shape[-1]
            actor = make_actor(obs_dim, env.action_spec_unbatched, cfg.model.hidden,
                               cfg.model.activation, policy=cfg.model.policy)
        fpb = cfg.collector.frames_per_batch
        total = fpb * (batches + 1)
        if len(groups) > 1:  # collector.interleave: the recipe's InterleavedCollector
            self.collector = InterleavedCollector(
                groups, actor or RandomPolicy(env.full_action_spec), frames_per_batch=fpb,
                total_frames=total)
        else:
            self.collector = Collector(env, actor, frames_per_batch=fpb, total_frames=total,
                                       device="cpu", auto_register_policy_transforms=False,
                                       track_traj_ids=False)
        self.it = iter(self.collector)
        next(self.it)  # warm-up batch

    def chunk(self) -> float:
        """Frames/s of the next batch."""
        start = time.perf_counter()
        frames = next(self.it).numel()
        return frames / (time.perf_counter() - start)

    def close(self) -> None:
        self.collector.shutdown()


def measure(env_id: str, name: str, overrides: tuple, target: float, raw_steps: int | None,
            batches: int, repeats: int) -> dict:
    """Each repeat builds every stream anew (seeded by the repeat) and takes ``batches``
    rounds; a round times one chunk of each stream in turn: raw, pipeline, pipeline with
    a random policy, raw with gymnasium's default frames. A ratio pairs the two chunks of
    one round, a few seconds apart, so a change in the machine's load between rounds
    cancels; the reported ratio is the median of the paired ones."""
    cfg = recipe_config(name, overrides)
    # the baseline steps the same ALE frames as the pipeline (grayscale when the emulator
    # renders it); gymnasium's default RGB frames are measured beside it when they differ
    same = (atari_make_kwargs(V5_FRAME_SKIP, V5_STICKY_ACTIONS, cfg.env.grayscale)
            if env_id.startswith("ALE/") else {})
    differs = same.get("obs_type", "rgb") != "rgb"
    chunk = raw_steps or cfg.collector.frames_per_batch  # a raw chunk: one batch's frames
    rates = {k: [] for k in ("raw", "raw_default_obs", "pipeline", "pipeline_random_policy")}
    native = cfg.env.get("backend", "gymnasium") == "ale_vector"
    differs = differs and not native
    # interleaved groups: each group's emulator threads (one group steps at a time) for
    # the baseline, and all groups' threads in one env as the second, stricter one
    groups = cfg.collector.get("interleave", 1)
    threads = (emulator_threads(cfg.env.emulator_threads, cfg.env.num_envs // groups)
               if native else None)
    all_threads = native and groups > 1
    for r in range(repeats):
        raw = (RawVectorStream(env_id, cfg.env.num_envs, r, threads)
               if native else RawStream(env_id, cfg.env.num_envs, r, same))
        raw_default = (RawStream(env_id, cfg.env.num_envs, r, {}) if differs else
                       RawVectorStream(env_id, cfg.env.num_envs, r, threads * groups)
                       if all_threads else None)
        pipe = PipelineStream(cfg, True, r, batches)
        rand = PipelineStream(cfg, False, r, batches)
        for _ in range(batches):
            rates["raw"].append(raw.chunk(chunk))
            rates["pipeline"].append(pipe.chunk())
            rates["pipeline_random_policy"].append(rand.chunk())
            rates["raw_default_obs"].append(raw_default.chunk(chunk)
                                            if raw_default is not None else rates["raw"][-1])
        for stream in (raw, raw_default, pipe, rand):
            if stream is not None:
                stream.close()
    med = {k: statistics.median(v) for k, v in rates.items()}

    def pairs(num: str, den: str) -> list[float]:
        return [a / b for a, b in zip(rates[num], rates[den], strict=True)]

    paired_ratios = pairs("pipeline", "raw")
    ratio = statistics.median(paired_ratios)
    return {"env": env_id, "config": " ".join([f"recipes/trpo/{name}.yaml", *overrides]),
            "num_envs": cfg.env.num_envs, "frames_per_batch": cfg.collector.frames_per_batch,
            "raw_steps_per_s": med["raw"], "emulator_threads": threads,
            # the second baseline: gymnasium's default RGB frames where the pipeline's
            # differ, or (interleaved groups) one env with all the groups' emulator threads
            "second_baseline": ("gymnasium's default frames" if differs else
                                f"{threads * groups} emulator threads" if all_threads else None),
            "raw_default_obs_steps_per_s": med["raw_default_obs"],
            "ratio_vs_default_obs": (statistics.median(pairs("pipeline", "raw_default_obs"))
                                     if differs or all_threads else None),
            "pipeline_frames_per_s": med["pipeline"],
            "pipeline_random_policy_frames_per_s": med["pipeline_random_policy"],
            "ratio": ratio, "ratio_of_medians": med["pipeline"] / med["raw"],
            "ratio_random_policy": statistics.median(pairs("pipeline_random_policy", "raw")),
            "paired_ratios": paired_ratios,
            "target": target, "met": ratio >= target, "date": str(date.today()),
            "rounds": len(rates["raw"]), "samples": rates}


def merge(previous: list[dict], rows: list[dict]) -> list[dict]:
    """This run's rows, and the previous file's rows of the cases it did not measure
    (``--envs`` a subset), in CASES order: each keeps its own date and command."""
    measured = {r["config"] for r in rows}
    # rows without a date and command predate per-row provenance (and env.grayscale): drop
    kept = [r for r in previous if r["config"] not in measured and "date" in r and "command" in r]
    order = {" ".join([f"recipes/trpo/{name}.yaml", *ov]): i
             for i, (_, name, ov, _) in enumerate(CASES)}
    return sorted(kept + rows, key=lambda r: order.get(r["config"], len(order)))


def median_interval(values: list[float]) -> tuple[float, float]:
    """Bootstrap 95% interval of the median of the paired ratios (protocol.py)."""
    return bootstrap_ci(values) if len(values) > 1 else (math.nan, math.nan)


def interval(values: list[float]) -> str:
    lo, hi = median_interval(values)
    return "—" if math.isnan(lo) else f"{100 * lo:.1f}–{100 * hi:.1f}%"


def verdict(row: dict) -> str:
    """``yes`` / ``**no**`` on the median, and "within noise" when its interval reaches
    across the target."""
    lo, hi = median_interval(row.get("paired_ratios", []))
    if row["ratio"] >= row["target"]:
        return "yes, within noise" if lo < row["target"] else "yes"
    return "**no**, within noise" if hi >= row["target"] else "**no**"


def rounds(row: dict) -> str:
    """``3 × 4 rounds``: repeats × rounds per repeat."""
    repeats, total = row.get("repeats"), row.get("rounds")
    if repeats and total:
        return f"{repeats} × {total // repeats} rounds"
    return f"×{repeats or '?'}"


def to_markdown(rows: list[dict]) -> str:
    lines = [
        "Collection ceiling, one torch thread. Rates are medians over the row's rounds; a "
        "ratio is the median over rounds of pipeline ÷ raw timed seconds apart in one round, "
        "with a bootstrap 95% interval of that median (\"within noise\": the interval "
        "reaches across the target); each row's date, repeats × rounds and command beside "
        f"it. {platform.machine()}, torch {torch.__version__}, gymnasium {gym.__version__}.",
        "",
        "| env (recipe config) | envs × frames/batch | raw gymnasium steps/s (the "
        "pipeline's ALE frames) | pipeline frames/s | pipeline ÷ raw | its 95% interval "
        "| target | met | pipeline, random policy ÷ raw | pipeline ÷ a second raw "
        "baseline: gymnasium's default frames, or all the interleaved groups' emulator "
        "threads in one env | date, command |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        vs_default = (f"{100 * r['ratio_vs_default_obs']:.1f}%"
                      + (f" ({r['second_baseline']}: {r['raw_default_obs_steps_per_s']:,.0f})"
                         if (r.get("second_baseline") or "").endswith("threads") else "")
                      if r.get("ratio_vs_default_obs") is not None else "—")
        lines.append(
            f"| {r['env']} (`{r['config']}`) | {r['num_envs']} × {r['frames_per_batch']:,} "
            f"| {r['raw_steps_per_s']:,.0f} | {r['pipeline_frames_per_s']:,.0f} "
            f"| {100 * r['ratio']:.1f}% | {interval(r.get('paired_ratios', []))} "
            f"| ≥ {100 * r['target']:.0f}% | {verdict(r)} "
            f"| {100 * r['ratio_random_policy']:.1f}% | {vs_default} "
            f"| {r.get('date', '?')}, {rounds(r)}, {provenance(r)}`{r.get('command', '?')}` |")
    return "\n".join(lines) + "\n"


def provenance(row: dict) -> str:
    """``commit …, cpu, `` for the rows that record them (the older rows do not)."""
    parts = [f"commit {row['commit'][:12]}" if "commit" in row else None, row.get("cpu")]
    return "".join(f"{part}, " for part in parts if part)


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", default=",".join(ENV_IDS), help=f"from {ENV_IDS}")
    parser.add_argument("--raw-steps", type=int, default=None,
                        help="raw steps per chunk (default: one batch's frames)")
    parser.add_argument("--batches", type=int, default=None,
                        help="rounds per repeat (CartPole 20, Breakout 4)")
    parser.add_argument("--repeats", type=int, default=None, help="3; 1 with --quick")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--only", default=None, metavar="OVERRIDE",
                        help="only the cases with this override, e.g. env.backend=ale_vector")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    repeats = args.repeats or (1 if args.quick else 3)
    rows = []
    chosen = [e for e in args.envs.split(",") if e]
    for env_id in chosen:
        if env_id not in ENV_IDS:
            parser.error(f"--envs: {env_id!r} is not one of {ENV_IDS}")
    cases = [case for case in CASES if case[0] in chosen
             and (args.only is None or args.only in case[2])]
    if not cases:
        parser.error(f"--only: no case of {chosen} has the override {args.only!r} "
                     f"(cases: {[list(case[2]) for case in CASES if case[0] in chosen]})")
    stamp, cpu = git_commit(args.out), machine()["cpu"]
    for env_id, name, overrides, target in cases:
        atari = env_id.startswith("ALE/")
        batches = args.batches or ((1 if atari else 4) if args.quick else (4 if atari else 20))
        rows.append(measure(env_id, name, overrides, target, args.raw_steps, batches, repeats))
        r = rows[-1]
        print(f"{env_id} ({r['config']}): raw {r['raw_steps_per_s']:,.0f} steps/s, pipeline "
              f"{r['pipeline_frames_per_s']:,.0f} frames/s ({100 * r['ratio']:.1f}%, target "
              f"{100 * r['target']:.0f}%)", flush=True)
    command = recorded_command("collection_ceiling.py", sys.argv[1:] if argv is None else argv)
    for r in rows:
        r["command"], r["repeats"], r["commit"], r["cpu"] = command, repeats, stamp, cpu
    saved = args.out / "collection_ceiling.json"
    rows = merge(json.loads(saved.read_text()) if saved.exists() else [], rows)
    write_result(args.out, "collection_ceiling", rows, to_markdown(rows))
    return rows


if __name__ == "__main__":
    main()
