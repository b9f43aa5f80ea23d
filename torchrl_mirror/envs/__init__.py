"""TorchRL environments built by torchrl_mirror."""

from torchrl_mirror.envs.finite_mdp import FiniteMDPEnv

__all__ = ["FiniteMDPEnv"]
