r"""MinAtar games (Young & Tian, 2019) as the recipes' envs: ``MinAtar/Breakout-v1`` and
the other four, 10×10 miniature Atari games with no ROM, about 50k steps/s here.

A MinAtar observation is a 10×10 grid of boolean channels (4 for Breakout: paddle,
ball, trail, bricks). The recipes' policies are MLPs, so TorchRL's
``FlattenObservation`` turns it into a 10·10·C vector and ``DTypeCastTransform`` into
float32 in {0, 1}. The ``-v1`` ids use the game's minimal action set (3 actions on
Breakout), the ``-v0`` ids all 6. MinAtar's own defaults are kept: sticky actions with
probability 0.1 and difficulty ramping; episodes end at game over, with no step cap.

MinAtar is an optional dependency: ``pip install 'torchrl-mirror[minatar]'``.

Example:
    >>> from torchrl_mirror.envs import make_env
    >>> env = make_env("MinAtar/Breakout-v1", num_envs=2, seed=0)
    >>> env.rollout(3)["observation"].shape
    torch.Size([2, 3, 400])
"""

from __future__ import annotations

import torch
from torchrl.envs import DTypeCastTransform, FlattenObservation, Transform

__all__ = ["is_minatar", "register_minatar", "minatar_transforms"]

MINATAR_PREFIX = "MinAtar/"


def is_minatar(env_id: str) -> bool:
    """Whether ``env_id`` names a MinAtar game (``MinAtar/...``).

    Example:
        >>> is_minatar("MinAtar/Breakout-v1"), is_minatar("ALE/Breakout-v5")
        (True, False)
    """
    return env_id.startswith(MINATAR_PREFIX)


def register_minatar() -> None:
    """Register MinAtar's gymnasium ids (``MinAtar/Breakout-v1``, ...) once; raise
    ``ImportError`` naming the ``minatar`` extra when the package is missing."""
    import gymnasium as gym

    if "MinAtar/Breakout-v1" in gym.registry:
        return
    try:
        from minatar.gym import register_envs
    except ImportError as error:
        raise ImportError("env.id: MinAtar games need the minatar package: "
                          "pip install 'torchrl-mirror[minatar]'") from error
    register_envs()


def minatar_transforms() -> list[Transform]:
    """TorchRL transforms from MinAtar's [..., 10, 10, C] boolean grid to a float32
    vector of length 100·C.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.envs import Compose
        >>> grid = torch.zeros(2, 10, 10, 4, dtype=torch.bool)
        >>> td = Compose(*minatar_transforms())(TensorDict({"observation": grid}, [2]))
        >>> td["observation"].shape, td["observation"].dtype
        (torch.Size([2, 400]), torch.float32)
    """
    keys = {"in_keys": ["observation"]}
    return [FlattenObservation(-3, -1, **keys),
            DTypeCastTransform(torch.bool, torch.float32, **keys)]
