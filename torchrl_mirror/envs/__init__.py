"""TorchRL environments built by torchrl_mirror."""

from torchrl_mirror.envs.finite_ids import is_finite, parse_finite_id
from torchrl_mirror.envs.finite_mdp import FiniteMDPEnv
from torchrl_mirror.envs.gym import (
    NORMALIZE_MODES,
    bounds_normalization,
    check_env_id,
    is_atari,
    make_env,
)
from torchrl_mirror.envs.linear_resize import LinearResize
from torchrl_mirror.envs.minatar import is_minatar
from torchrl_mirror.envs.snapshot import env_state, is_restorable, load_env_state
from torchrl_mirror.envs.staggered_start import StaggeredStart
from torchrl_mirror.envs.vine import VineSampler

__all__ = ["FiniteMDPEnv", "make_env", "is_atari", "check_env_id", "VineSampler", "is_finite",
           "parse_finite_id", "LinearResize", "env_state", "load_env_state", "is_minatar",
           "NORMALIZE_MODES", "bounds_normalization", "is_restorable", "StaggeredStart"]
