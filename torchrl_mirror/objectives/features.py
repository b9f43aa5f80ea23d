r"""Feature maps for value functions that are linear in features, V(s) = θᵀ φ(s).

REPS (Peters et al. 2010; garage) fits V linear in hand-made features. These maps are
``torch.nn.Module`` s, so :func:`linear_value_network` wraps any of them into a TorchRL
value network that :class:`~torchrl_mirror.objectives.REPSDualLoss` (or any TorchRL loss)
can use.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> value = linear_value_network(PolynomialFeatures(3))
    >>> value(TensorDict({"observation": torch.ones(2, 3)}, [2]))["state_value"].shape
    torch.Size([2, 1])
"""

from __future__ import annotations

import math

import torch
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey

__all__ = [
    "IdentityFeatures",
    "PolynomialFeatures",
    "RandomFourierFeatures",
    "linear_value_network",
]


class IdentityFeatures(torch.nn.Module):
    """φ(o) = o: with one-hot observations of a finite MDP, V is tabular.

    Args:
        obs_dim: the observation size d (= number of features).
    """

    def __init__(self, obs_dim: int) -> None:
        super().__init__()
        if obs_dim < 1:
            raise ValueError(f"obs_dim must be ≥ 1, got {obs_dim}")
        self.out_features = obs_dim

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return observation


class PolynomialFeatures(torch.nn.Module):
    """φ(o) = [o, o², 1] — the classic REPS / garage features.

    Args:
        obs_dim: the observation size d; the output has 2d + 1 features.
    """

    def __init__(self, obs_dim: int) -> None:
        super().__init__()
        if obs_dim < 1:
            raise ValueError(f"obs_dim must be ≥ 1, got {obs_dim}")
        self.obs_dim = obs_dim
        self.out_features = 2 * obs_dim + 1

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        ones = torch.ones_like(observation[..., :1])
        return torch.cat([observation, observation**2, ones], -1)


class RandomFourierFeatures(torch.nn.Module):
    r"""φ(o) = √(2/m) cos(W o / ℓ + b), W ∼ N(0, I), b ∼ U[0, 2π) (Rahimi & Recht 2007):
    a linear V in these features approximates an RBF-kernel regression with length
    scale ℓ.

    Args:
        obs_dim: the observation size d.
        n_features: m.
        length_scale: ℓ > 0.
        seed: seed of the fixed random projection.
    """

    def __init__(
        self, obs_dim: int, n_features: int = 100, length_scale: float = 1.0, seed: int = 0
    ) -> None:
        super().__init__()
        if n_features < 1 or not length_scale > 0:
            raise ValueError(
                f"n_features must be ≥ 1 and length_scale > 0, got {n_features}, {length_scale}"
            )
        g = torch.Generator().manual_seed(seed)
        self.register_buffer("weight", torch.randn(n_features, obs_dim, generator=g) / length_scale)
        self.register_buffer("phase", 2 * math.pi * torch.rand(n_features, generator=g))
        self.out_features = n_features

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        projection = observation @ self.weight.T.to(observation.dtype) + self.phase
        return math.sqrt(2.0 / self.out_features) * torch.cos(projection)


def linear_value_network(
    features: torch.nn.Module,
    in_key: NestedKey = "observation",
    out_key: NestedKey = "state_value",
) -> TensorDictModule:
    """V(s) = θᵀ φ(s) as a TorchRL TensorDictModule (θ initialised at 0)."""
    linear = torch.nn.Linear(features.out_features, 1, bias=False)
    torch.nn.init.zeros_(linear.weight)
    return TensorDictModule(torch.nn.Sequential(features, linear), [in_key], [out_key])
