"""The collection ceiling: raw gymnasium vector-env steps/s against the recipe's pipeline.

    bash .ci/venv python benchmarks/collection_ceiling.py            # CartPole-v1, Breakout
    bash .ci/venv python benchmarks/collection_ceiling.py --quick    # fewer frames, 1 repeat

For each case, with the TRPO recipe's own settings (``recipes/trpo/config.yaml`` and
``config_fast.yaml`` for CartPole-v1, ``config_atari.yaml`` for ALE/Breakout-v5:
``env.num_envs`` copies, ``collector.frames_per_batch``, the policy of ``model``), one
torch thread:

- raw: a gymnasium ``SyncVectorEnv`` of ``num_envs`` copies stepped with random actions
  (Breakout: v5's frame skip 4 and sticky actions, and the same ALE frames the pipeline
  asks for: 210×160 grayscale by default, RGB with ``env.grayscale=transform``; when
  they differ, gymnasium's default RGB frames are measured too, as a second baseline);
- pipeline: ``torchrl_mirror.envs.make_env`` (SyncVectorEnv with DISABLED autoreset in
  TorchRL's GymWrapper; Breakout with the seed's 64×64 grayscale frames, grayscale by the
  emulator as the recipe does, and by TorchRL's GrayScale on RGB frames with
  ``env.grayscale=transform``; ``torchrl_mirror/envs/atari.py``) under
  ``torchrl.collectors.Collector`` with the recipe's actor, as recipes/trpo/train.py
  builds it;
- pipeline, random policy: the same collector with no policy (TorchRL's random policy),
  which separates the env side's cost from the policy's.

The ratio pipeline ÷ raw (the raw env stepping the pipeline's own ALE frames, the stricter
baseline) is reported against the targets (≥ 30% on CartPole-v1, ≥ 70% on Breakout).
Each figure is the median over ``--repeats``, all measured in turn within each repeat; the
first batch of each collector is a warm-up and not timed. About 2 minutes for CartPole and
5 per Breakout case at 3 repeats on a quiet machine (30 s with --quick). Writes
collection_ceiling.{json,md} into --out (default benchmarks/results). Reported, never
asserted.
"""

from __future__ import annotations

import argparse
import json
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

from torchrl_mirror.envs import make_env
from torchrl_mirror.envs.atari import V5_FRAME_SKIP, V5_STICKY_ACTIONS, atari_make_kwargs
from torchrl_mirror.models import make_actor

ROOT = Path(__file__).resolve().parents[1]
CASES = [  # (env id, recipe config, overrides, target ratio)
    ("CartPole-v1", "config", (), 0.30),
    ("CartPole-v1", "config_fast", (), 0.30),
    ("ALE/Breakout-v5", "config_atari", ("env.grayscale=transform",), 0.70),
    ("ALE/Breakout-v5", "config_atari", (), 0.70),
]
ENV_IDS = sorted({case[0] for case in CASES})


def recipe_config(name: str, overrides=()):
    with initialize_config_dir(config_dir=str(ROOT / "recipes" / "trpo"), version_base=None):
        return compose(config_name=name, overrides=list(overrides))


def raw_steps_per_s(env_id: str, num_envs: int, steps: int, seed: int = 0,
                    make_kwargs: dict | None = None) -> float:
    """Random-action steps/s of a plain gymnasium SyncVectorEnv (autoreset as gymnasium's)
    of ``gym.make(env_id, **make_kwargs)``."""
    gym.register_envs(ale_py)
    vec = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **(make_kwargs or {}))]
                                   * num_envs)
    vec.reset(seed=seed)
    vec.action_space.seed(seed)
    actions = [vec.action_space.sample() for _ in range(64)]
    for i in range(8):  # warm-up
        vec.step(actions[i % 64])
    n = max(1, steps // num_envs)
    start = time.perf_counter()
    for i in range(n):
        vec.step(actions[i % 64])
    elapsed = time.perf_counter() - start
    vec.close()
    return n * num_envs / elapsed


def pipeline_frames_per_s(cfg, batches: int, with_policy: bool, seed: int = 0) -> float:
    """Frames/s of make_env + Collector as the TRPO recipe builds them (warm-up excluded)."""
    env = make_env(cfg.env.id, cfg.env.num_envs, seed=seed, grayscale=cfg.env.grayscale)
    actor = None
    if with_policy:
        obs_dim = env.observation_spec["observation"].shape[-1]
        actor = make_actor(obs_dim, env.action_spec_unbatched, cfg.model.hidden,
                           cfg.model.activation, policy=cfg.model.policy)
    fpb = cfg.collector.frames_per_batch
    collector = Collector(env, actor, frames_per_batch=fpb, total_frames=fpb * (batches + 1),
                          device="cpu", auto_register_policy_transforms=False,
                          track_traj_ids=False)
    it = iter(collector)
    next(it)  # warm-up batch
    frames, start = 0, time.perf_counter()
    for batch in it:
        frames += batch.numel()
    elapsed = time.perf_counter() - start
    collector.shutdown()
    return frames / elapsed


def measure(env_id: str, name: str, overrides: tuple, target: float, raw_steps: int,
            batches: int, repeats: int) -> dict:
    cfg = recipe_config(name, overrides)
    # the baseline steps the same ALE frames as the pipeline (grayscale when the emulator
    # renders it); gymnasium's default RGB frames are measured beside it when they differ
    same = (atari_make_kwargs(V5_FRAME_SKIP, V5_STICKY_ACTIONS, cfg.env.grayscale)
            if env_id.startswith("ALE/") else {})
    differs = same.get("obs_type", "rgb") != "rgb"
    raw, raw_default, pipe, rand = [], [], [], []
    for r in range(repeats):  # interleaved, so drift in the machine's load hits all
        raw.append(raw_steps_per_s(env_id, cfg.env.num_envs, raw_steps, seed=r,
                                   make_kwargs=same))
        raw_default.append(raw_steps_per_s(env_id, cfg.env.num_envs, raw_steps, seed=r)
                           if differs else raw[-1])
        pipe.append(pipeline_frames_per_s(cfg, batches, True, seed=r))
        rand.append(pipeline_frames_per_s(cfg, batches, False, seed=r))
    raw_m, raw_default_m, pipe_m, rand_m = (statistics.median(x)
                                            for x in (raw, raw_default, pipe, rand))
    return {"env": env_id, "config": " ".join([f"recipes/trpo/{name}.yaml", *overrides]),
            "num_envs": cfg.env.num_envs, "frames_per_batch": cfg.collector.frames_per_batch,
            "raw_steps_per_s": raw_m, "raw_default_obs_steps_per_s": raw_default_m,
            "ratio_vs_default_obs": pipe_m / raw_default_m, "pipeline_frames_per_s": pipe_m,
            "pipeline_random_policy_frames_per_s": rand_m,
            "ratio": pipe_m / raw_m, "ratio_random_policy": rand_m / raw_m, "target": target,
            "met": pipe_m / raw_m >= target, "date": str(date.today()),
            "samples": {"raw": raw, "raw_default_obs": raw_default, "pipeline": pipe,
                        "pipeline_random_policy": rand}}


def merge(previous: list[dict], rows: list[dict]) -> list[dict]:
    """This run's rows, and the previous file's rows of the cases it did not measure
    (``--envs`` a subset), in CASES order: each keeps its own date and command."""
    measured = {r["config"] for r in rows}
    # rows without a date and command predate per-row provenance (and env.grayscale): drop
    kept = [r for r in previous if r["config"] not in measured and "date" in r and "command" in r]
    order = {" ".join([f"recipes/trpo/{name}.yaml", *ov]): i
             for i, (_, name, ov, _) in enumerate(CASES)}
    return sorted(kept + rows, key=lambda r: order.get(r["config"], len(order)))


def to_markdown(rows: list[dict]) -> str:
    lines = [
        "Collection ceiling, one torch thread, each figure the median of the row's repeats "
        f"(its date, repeats and command beside it). {platform.machine()}, torch "
        f"{torch.__version__}, gymnasium {gym.__version__}. Ratios compare measurements "
        "taken in turn within one run.",
        "",
        "| env (recipe config) | envs × frames/batch | raw gymnasium steps/s (the "
        "pipeline's ALE frames) | pipeline frames/s | pipeline ÷ raw | target | met | "
        "pipeline, random policy ÷ raw | pipeline ÷ raw with gymnasium's default frames "
        "| date, command |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        vs_default = (f"{100 * r['ratio_vs_default_obs']:.1f}%"
                      if "ratio_vs_default_obs" in r else "—")
        lines.append(
            f"| {r['env']} (`{r['config']}`) | {r['num_envs']} × {r['frames_per_batch']:,} "
            f"| {r['raw_steps_per_s']:,.0f} | {r['pipeline_frames_per_s']:,.0f} "
            f"| {100 * r['ratio']:.1f}% | ≥ {100 * r['target']:.0f}% "
            f"| {'yes' if r['met'] else '**no**'} | {100 * r['ratio_random_policy']:.1f}% "
            f"| {vs_default} | {r.get('date', '?')}, ×{r.get('repeats', '?')}, "
            f"`{r.get('command', '?')}` |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", default=",".join(ENV_IDS), help=f"from {ENV_IDS}")
    parser.add_argument("--raw-steps", type=int, default=None,
                        help="raw steps per measurement (CartPole 100k, Breakout 8k)")
    parser.add_argument("--batches", type=int, default=None,
                        help="timed collector batches (CartPole 20, Breakout 3)")
    parser.add_argument("--repeats", type=int, default=None, help="3; 1 with --quick")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    repeats = args.repeats or (1 if args.quick else 3)
    rows = []
    chosen = [e for e in args.envs.split(",") if e]
    for env_id in chosen:
        if env_id not in ENV_IDS:
            parser.error(f"--envs: {env_id!r} is not one of {ENV_IDS}")
    for env_id, name, overrides, target in [case for case in CASES if case[0] in chosen]:
        atari = env_id.startswith("ALE/")
        raw_steps = args.raw_steps or ((2_000 if atari else 20_000) if args.quick
                                       else (8_000 if atari else 100_000))
        batches = args.batches or ((1 if atari else 4) if args.quick else (3 if atari else 20))
        rows.append(measure(env_id, name, overrides, target, raw_steps, batches, repeats))
        r = rows[-1]
        print(f"{env_id} ({r['config']}): raw {r['raw_steps_per_s']:,.0f} steps/s, pipeline "
              f"{r['pipeline_frames_per_s']:,.0f} frames/s ({100 * r['ratio']:.1f}%, target "
              f"{100 * r['target']:.0f}%)", flush=True)
    shown = list(sys.argv[1:] if argv is None else argv)
    if "--out" in shown:  # the output folder may be a path of this machine
        i = shown.index("--out")
        del shown[i:i + 2]
    command = " ".join(["bash .ci/venv python benchmarks/collection_ceiling.py", *shown])
    for r in rows:
        r["command"], r["repeats"] = command, repeats
    args.out.mkdir(parents=True, exist_ok=True)
    saved = args.out / "collection_ceiling.json"
    rows = merge(json.loads(saved.read_text()) if saved.exists() else [], rows)
    saved.write_text(json.dumps(rows, indent=1) + "\n")
    md = to_markdown(rows)
    (args.out / "collection_ceiling.md").write_text(md)
    print(md)
    return rows


if __name__ == "__main__":
    main()
