"""Config checks every recipe shares: device, threads, env, collector budget,
evaluation, logger, checkpoints. Each failure names its setting (see
:func:`~torchrl_mirror.training.check`)."""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import DictConfig

from torchrl_mirror.envs import check_env_id
from torchrl_mirror.envs.atari import check_grayscale
from torchrl_mirror.training.cli import ConfigError, check
from torchrl_mirror.training.evaluation import EVAL_POLICIES
from torchrl_mirror.training.threads import update_threads
from torchrl_mirror.training.tracker import LOGGER_BACKENDS, LOGGER_PACKAGES

__all__ = ["check_common", "env_options", "resolve_device", "configured_actor",
           "training_env_options"]


def resolve_device(name: str) -> torch.device:
    """``auto``: CUDA when present, else CPU; ``cpu`` / ``cuda`` as given."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def check_common(cfg: DictConfig, *, batch_key: str = "collector.frames_per_batch") -> None:
    """Check ``device``, ``seed``, ``threads`` (and ``update_threads``), ``env``, the frame
    budget, ``eval``, the layer widths ``model.hidden`` and ``model.critic_hidden``,
    ``logger`` and ``checkpoint``; ``batch_key`` names the per-iteration
    frame count (or ``None``)."""
    check(cfg.device in ("auto", "cpu", "cuda"), "device",
          f"auto, cpu or cuda, got {cfg.device!r}")
    check(cfg.device != "cuda" or torch.cuda.is_available(), "device", "cuda is not available")
    check(isinstance(cfg.seed, int) and not isinstance(cfg.seed, bool) and cfg.seed >= 0,
          "seed", f"must be an integer ≥ 0, got {cfg.seed!r}")
    check(isinstance(cfg.threads, int) and cfg.threads >= 1, "threads",
          f"must be an integer ≥ 1, got {cfg.threads!r}")
    if "update_threads" in cfg:  # the recipes whose update runs on its own thread count
        try:
            update_threads(cfg.update_threads, threads=cfg.threads)
        except ValueError as err:
            raise ConfigError(str(err)) from None
    try:
        check_env_id(cfg.env.id)
    except ValueError as err:
        raise ConfigError(str(err)) from None
    check(isinstance(cfg.env.num_envs, int) and cfg.env.num_envs >= 1, "env.num_envs",
          f"must be an integer ≥ 1, got {cfg.env.num_envs}")
    if "grayscale" in cfg.env:  # the recipes that take ALE ids
        try:
            check_grayscale(cfg.env.grayscale)
        except ValueError as err:
            raise ConfigError(str(err)) from None
    if "backend" in cfg.env:  # the recipes that take ALE ids
        from torchrl_mirror.envs.ale_vector import ATARI_BACKENDS, emulator_threads
        from torchrl_mirror.envs.gym import is_atari

        check(cfg.env.backend in ATARI_BACKENDS, "env.backend",
              f"one of {list(ATARI_BACKENDS)}, got {cfg.env.backend!r}")
        if cfg.env.backend == "ale_vector":
            check(is_atari(cfg.env.id), "env.backend",
                  f"ale_vector serves ALE ids (ALE/...), got env.id={cfg.env.id!r}")
            check(cfg.env.get("grayscale", "emulator") == "emulator", "env.backend",
                  "ale_vector renders grayscale in the emulator: set env.grayscale=emulator")
        try:
            emulator_threads(cfg.env.get("emulator_threads", 0), cfg.env.num_envs)
        except ValueError as err:
            raise ConfigError(str(err)) from None
    if cfg.env.get("stagger_starts", False):
        from torchrl_mirror.envs.gym import check_staggerable

        try:
            check_staggerable(cfg.env.id, cfg.env.get("backend", "gymnasium"))
        except ValueError as err:
            raise ConfigError(str(err)) from None
    if "physics" in cfg.env:
        from torchrl_mirror.envs.gym import check_physics

        try:
            check_physics(cfg.env.id, cfg.env.physics)
        except ValueError as err:
            raise ConfigError(str(err)) from None
    if "reward_scale" in cfg.env:
        from torchrl_mirror.envs.gym import is_reward_scale

        check(is_reward_scale(cfg.env.reward_scale), "env.reward_scale",
              f"must be a finite number > 0, got {cfg.env.reward_scale!r}")
    if batch_key is not None:
        fpb = cfg.collector.frames_per_batch
        check(isinstance(fpb, int) and fpb >= cfg.env.num_envs and fpb % cfg.env.num_envs == 0,
              batch_key,
              f"must be a positive multiple of env.num_envs={cfg.env.num_envs}, got {fpb}")
        check(cfg.collector.total_frames >= fpb, "collector.total_frames",
              f"must be ≥ {batch_key}={fpb}, got {cfg.collector.total_frames}")
    for key in ("interval_frames", "episodes", "max_steps"):
        check(cfg.eval[key] >= 1, f"eval.{key}", f"must be ≥ 1, got {cfg.eval[key]!r}")
    if "model" in cfg:
        for key in ("hidden", "critic_hidden"):
            widths = cfg.model.get(key)
            check(widths is None or all(isinstance(w, int) and not isinstance(w, bool)
                                        and w >= 1 for w in widths), f"model.{key}",
                  f"must be a list of layer widths, integers ≥ 1, got {widths!r}")
    check(cfg.eval.policy in EVAL_POLICIES, "eval.policy",
          f"one of {sorted(EVAL_POLICIES)}, got {cfg.eval.policy!r}")
    check(cfg.logger.backend in LOGGER_BACKENDS, "logger.backend",
          f"one of {list(LOGGER_BACKENDS)}, got {cfg.logger.backend!r}")
    package = LOGGER_PACKAGES.get(cfg.logger.backend)
    if package is not None:
        import importlib.util

        check(importlib.util.find_spec(package) is not None, "logger.backend",
              f"{package} is not installed (pip install 'torchrl-mirror[{package}]')")
    for key in ("interval", "interval_frames"):
        if key in cfg.checkpoint:
            check(cfg.checkpoint[key] >= 0, f"checkpoint.{key}",
                  f"must be ≥ 0, got {cfg.checkpoint[key]}")
    if cfg.checkpoint.resume is not None:
        check(Path(cfg.checkpoint.resume).exists(), "checkpoint.resume",
              f"no such file or folder {cfg.checkpoint.resume!r}")


def env_options(cfg: DictConfig) -> dict:
    """The ``make_env`` keywords a recipe's config sets besides the id, the copies and the
    seed (``grayscale=``, ``normalize=``, ``backend=``, ``emulator_threads=`` and
    ``physics=`` from the ``env`` settings of those names, where the recipe has them), so
    the training env, the evaluation env, the vine and every worker build the same
    observations.

    Example:
        >>> from omegaconf import OmegaConf
        >>> env_options(OmegaConf.create({"env": {"id": "ALE/Breakout-v5",
        ...                                       "grayscale": "emulator"}}))
        {'grayscale': 'emulator'}
    """
    return {key: cfg.env[key] for key in ("grayscale", "normalize", "backend",
                                          "emulator_threads", "physics") if key in cfg.env}


def training_env_options(cfg: DictConfig) -> dict:
    """:func:`env_options` and, for the training envs only, ``stagger_starts=`` from
    ``env.stagger_starts`` and ``reward_scale=`` from ``env.reward_scale`` where the recipe
    has them (evaluation episodes start whole and report the env's own return).

    Example:
        >>> from omegaconf import OmegaConf
        >>> training_env_options(OmegaConf.create({"env": {"id": "Pendulum-v1",
        ...                                                "stagger_starts": True}}))
        {'stagger_starts': True}
    """
    options = env_options(cfg)
    if "stagger_starts" in cfg.env:
        options["stagger_starts"] = bool(cfg.env.stagger_starts)
    if "reward_scale" in cfg.env:
        options["reward_scale"] = float(cfg.env.reward_scale)
    return options


def logger_options(cfg: DictConfig) -> dict:
    """The :class:`~torchrl_mirror.training.Tracker` keywords of ``cfg.logger``: the
    backend, the wandb / trackio project, wandb's offline mode, and the whole resolved
    config as the hyperparameters to log.

    Example:
        >>> from omegaconf import OmegaConf
        >>> cfg = OmegaConf.create({"seed": 0, "logger": {"backend": "csv"}})
        >>> logger_options(cfg)["hparams"]
        {'seed': 0, 'logger': {'backend': 'csv'}}
    """
    from omegaconf import OmegaConf

    return {"logger_backend": cfg.logger.backend,
            "logger_project": cfg.logger.get("project", "torchrl_mirror"),
            "logger_offline": cfg.logger.get("offline", True),
            "hparams": OmegaConf.to_container(cfg, resolve=True)}


def configured_actor(cfg: DictConfig, obs_dim: int, action_spec):
    """The recipe's policy from ``cfg.model`` (``hidden``, ``activation``, ``policy`` and,
    if present, ``initial_log_std`` and ``scale``); a policy that cannot serve
    ``action_spec`` is a ``ConfigError`` naming ``model.policy`` and the env, an unknown
    ``scale`` one naming ``model.scale``."""
    from torchrl_mirror.models import SCALES, make_actor

    scale = cfg.model.get("scale", "state_independent")
    if scale not in SCALES:
        raise ConfigError(f"model.scale must be one of {list(SCALES)}, got {scale!r}")
    try:
        return make_actor(obs_dim, action_spec, cfg.model.hidden, cfg.model.activation,
                          initial_log_std=cfg.model.get("initial_log_std", 0.0),
                          policy=cfg.model.policy, scale=scale)
    except ValueError as err:
        raise ConfigError(f"model.policy: {err} (env.id={cfg.env.id})") from None
