"""Plumbing every recipe shares: the command line, config checks, the run folder,
atomic checkpoints, deterministic evaluation, summaries and learning curves."""

from torchrl_mirror.training.checkpoint import (
    changed_settings,
    check_same_env,
    flatten_config,
    load_checkpoint,
    parameter_checksum,
    save_checkpoint,
)
from torchrl_mirror.training.checks import (
    check_common,
    configured_actor,
    env_options,
    logger_options,
    resolve_device,
    training_env_options,
)
from torchrl_mirror.training.cli import (
    ConfigError,
    check,
    check_added_settings,
    check_types,
    compose_config,
    hydra_main,
    run_recipe,
)
from torchrl_mirror.training.critic import fit_critic
from torchrl_mirror.training.evaluation import (
    EVAL_POLICIES,
    EVAL_SEED_OFFSET,
    Evaluator,
    episode_returns,
    evaluate_policy,
    evaluation_seed,
    exact_average_reward,
    make_evaluator,
)
from torchrl_mirror.training.interleaved_collector import InterleavedCollector, make_env_groups
from torchrl_mirror.training.provenance import code_version
from torchrl_mirror.training.ray_collector import make_ray_collector
from torchrl_mirror.training.resume import (
    collector_state,
    load_collector_state,
    load_rng_state,
    load_runtime_state,
    rng_state,
    runtime_state,
    saved_runtime,
)
from torchrl_mirror.training.run_folder import RunFolder
from torchrl_mirror.training.summary import EvalCurve, frames_to_threshold
from torchrl_mirror.training.threads import (
    available_cores,
    hydra_jobs_side_by_side,
    resumed_update_threads,
    torch_threads,
    update_threads,
)
from torchrl_mirror.training.tracker import (
    LOGGER_BACKENDS,
    Tracker,
    flat_hparams,
    make_logger,
)
from torchrl_mirror.training.workers import WorkerControl, WorkerError, WorkerPool

__all__ = [
    "ConfigError",
    "check",
    "compose_config",
    "run_recipe",
    "hydra_main",
    "check_added_settings",
    "check_types",
    "make_ray_collector",
    "InterleavedCollector",
    "make_env_groups",
    "RunFolder",
    "save_checkpoint",
    "load_checkpoint",
    "check_same_env",
    "changed_settings",
    "flatten_config",
    "parameter_checksum",
    "evaluate_policy",
    "EVAL_POLICIES",
    "EVAL_SEED_OFFSET",
    "evaluation_seed",
    "episode_returns",
    "exact_average_reward",
    "make_evaluator",
    "Evaluator",
    "runtime_state",
    "saved_runtime",
    "load_runtime_state",
    "rng_state",
    "load_rng_state",
    "collector_state",
    "load_collector_state",
    "EvalCurve",
    "frames_to_threshold",
    "Tracker",
    "LOGGER_BACKENDS",
    "flat_hparams",
    "make_logger",
    "check_common",
    "env_options",
    "training_env_options",
    "logger_options",
    "resolve_device",
    "configured_actor",
    "fit_critic",
    "code_version",
    "available_cores",
    "hydra_jobs_side_by_side",
    "resumed_update_threads",
    "torch_threads",
    "update_threads",
    "WorkerPool",
    "WorkerControl",
    "WorkerError",
]
