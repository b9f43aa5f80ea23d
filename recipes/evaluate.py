"""Evaluate a saved policy: any recipe's checkpoint, on fresh seeded copies of its env.

The periodic evaluation during training is a few episodes (4 on Breakout); this gives
the same policy as many episodes as asked, with a standard error, on the frames it was
trained on (the checkpoint's own config: env id, ``env.grayscale``, model).

    python recipes/evaluate.py outputs/trpo/RUN/checkpoints/iteration_000488.pt
    python recipes/evaluate.py RUN/checkpoints --episodes 32 --policy sample  # latest *.pt

Prints one JSON object: checkpoint, frames, env, policy, episodes, seed, mean, stderr
(σ/√n of the episode returns) and the returns themselves. On ``finite/...`` ids it
prints the exact average reward ρ(π) instead (``mean``; no episodes). The episodes are
the first of each of ``--episodes`` batched copies seeded with ``--seed`` (default 20000;
the training evaluation of run seed s uses 10000 + episodes·s onward, ``evaluation_seed``,
so for seeds below 1,000 these are other episodes).

``--override env.KEY=VALUE`` (repeatable) changes one of the settings that build the
evaluation env (``env.backend``, ``env.grayscale``, ``env.normalize``,
``env.emulator_threads``, ``env.physics``, and on ALE ids
``env.repeat_action_probability``, v5's 0.25 sticky actions) before the env is built, so
a policy trained on one Atari backend's frames is scored on the other's (the network is
the same: both give 4096-vectors and the minimal action set), or without sticky actions.
The output then records ``overrides``.

    python recipes/evaluate.py RUN/checkpoints --episodes 32 --policy sample \
        --override env.backend=gymnasium
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import torch
from omegaconf import OmegaConf

from torchrl_mirror.envs import is_atari, is_finite, make_env, parse_finite_id
from torchrl_mirror.envs.atari import check_sticky_actions
from torchrl_mirror.training import (
    EVAL_POLICIES,
    ConfigError,
    configured_actor,
    env_options,
    episode_returns,
    exact_average_reward,
    load_checkpoint,
)

OVERRIDABLE = ("backend", "grayscale", "normalize", "emulator_threads", "physics",
               "repeat_action_probability")


def parse_overrides(overrides: list[str]) -> dict[str, object]:
    """``["env.backend=gymnasium"]`` → ``{"backend": "gymnasium"}``: the env settings of
    :data:`OVERRIDABLE`, each value read as YAML (so ``1`` is an int, ``null`` is None).

    Example:
        >>> parse_overrides(["env.backend=gymnasium", "env.emulator_threads=1"])
        {'backend': 'gymnasium', 'emulator_threads': 1}
    """
    parsed: dict[str, object] = {}
    for override in overrides:
        key, sep, value = override.partition("=")
        name = key.removeprefix("env.")
        if not sep or not value or not key.startswith("env.") or name not in OVERRIDABLE:
            raise ConfigError(f"--override: env.KEY=VALUE with KEY one of {list(OVERRIDABLE)}, "
                              f"got {override!r}")
        parsed[name] = OmegaConf.from_dotlist([f"value={value}"]).value  # YAML, as Hydra
    return parsed


def evaluate(path: str, episodes: int, policy: str | None, seed: int,
             max_steps: int | None, overrides: list[str] | None = None) -> dict:
    changes = parse_overrides(overrides or [])
    state = load_checkpoint(path, setting="checkpoint")
    if not isinstance(state.get("config"), dict) or "actor" not in state:
        raise ConfigError(f"checkpoint: {path!r} holds no config and actor to evaluate")
    cfg = OmegaConf.create(state["config"])
    if changes and is_finite(cfg.env.id):
        raise ConfigError(f"--override: {cfg.env.id} is an exact finite MDP: it has no "
                          "env settings to change")
    sticky = changes.get("repeat_action_probability")  # not a config key: make_env's own
    if sticky is not None:
        try:
            changes["repeat_action_probability"] = check_sticky_actions(
                sticky, "env.repeat_action_probability")
        except ValueError as err:
            raise ConfigError(f"--override: {err}") from None
        if not is_atari(cfg.env.id):
            raise ConfigError(f"--override: env.repeat_action_probability is for ALE ids, "
                              f"got {cfg.env.id}")
    for name, value in changes.items():
        if name != "repeat_action_probability":
            cfg.env[name] = value
    options = env_options(cfg)
    if sticky is not None:
        options["repeat_action_probability"] = changes["repeat_action_probability"]
    policy = policy or cfg.eval.policy
    if policy not in EVAL_POLICIES:
        raise ConfigError(f"--policy: one of {sorted(EVAL_POLICIES)}, got {policy!r}")
    if episodes < 1:
        raise ConfigError(f"--episodes: must be ≥ 1, got {episodes}")
    try:
        env = make_env(cfg.env.id, 1 if is_finite(cfg.env.id) else episodes, seed=seed,
                       **options)
    except ValueError as err:  # a setting make_env refuses, named in its message
        raise ConfigError(str(err)) from None
    actor = configured_actor(cfg, env.observation_spec["observation"].shape[-1],
                             env.action_spec_unbatched)
    actor.load_state_dict(state["actor"])
    out = {"checkpoint": str(path), "frames": state.get("frames"), "env": cfg.env.id}
    if changes:
        out["overrides"] = {f"env.{name}": value for name, value in changes.items()}
    if is_finite(cfg.env.id):
        return {**out, "policy": "exact", "mean": exact_average_reward(
            actor, parse_finite_id(cfg.env.id))}
    torch.manual_seed(seed)  # the sampled actions too: the same call, the same episodes
    returns = episode_returns(actor, env, cfg.eval.max_steps if max_steps is None
                              else max_steps, policy)
    stderr = (returns.std().item() / math.sqrt(episodes) if episodes > 1
              else None)  # JSON null: one episode has no spread (NaN is not JSON)
    return {**out, "policy": policy, "episodes": episodes, "seed": seed,
            "mean": returns.mean().item(), "stderr": stderr, "returns": returns.tolist()}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", help="a checkpoint file, or a folder (its latest *.pt)")
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--policy", default=None,
                        help="mode or sample (default: the checkpoint's eval.policy)")
    parser.add_argument("--seed", type=int, default=20_000)
    parser.add_argument("--max-steps", type=int, default=None,
                        help="per episode (default: the checkpoint's eval.max_steps)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--override", action="append", default=[], metavar="env.KEY=VALUE",
                        help=f"change an env setting before the env is built (KEY one of "
                             f"{', '.join(OVERRIDABLE)}); repeatable")
    args = parser.parse_args(argv)
    try:
        for name, value, least in (("--seed", args.seed, 0), ("--max-steps", args.max_steps, 1),
                                   ("--threads", args.threads, 1)):
            if value is not None and value < least:
                raise ConfigError(f"{name}: must be ≥ {least}, got {value}")
        torch.set_num_threads(args.threads)
        result = evaluate(args.checkpoint, args.episodes, args.policy, args.seed,
                          args.max_steps, args.override)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
