r"""The report's Atari observation (§4.2.3): a 64×64 grayscale frame, flattened to a
4096-vector in [0, 1], built in one of two ways (``grayscale=``):

- ``"emulator"`` (the recipes' default): ALE renders grayscale itself
  (``obs_type="grayscale"``: each pixel is the luminance of its NTSC palette colour, so
  no RGB frame is ever built), and :class:`~torchrl_mirror.envs.linear_resize.LinearResize`
  finishes it: TorchRL's ``ToTensorImage`` (scale to [0, 1]) → ``Resize(64, 64)`` →
  ``FlattenObservation`` as two matrix products, equal to that chain to float32 rounding
  and 2.2× faster in ``benchmarks/frame_resize_cost.py``.
- ``"transform"``: ALE's RGB frames through TorchRL's ``ToTensorImage`` → ``GrayScale``
  → ``Resize(64, 64)`` → ``FlattenObservation``, the report's description word for word.

The two agree to within half a grey level: ALE uses the luminance weights of ITU-R 601
(0.299, 0.587, 0.114), the same as torchvision's ``rgb_to_grayscale`` (0.2989, 0.587,
0.114), but rounds to uint8 before the resize. ``tests/recipes/test_atari_frames.py``
checks the agreement along a Breakout rollout. ``"emulator"`` is the cheaper one: on
Breakout it skips building, converting and scaling three colour channels, and resizes by
matmul (``benchmarks/collection_ceiling.py`` measures both).

Example:
    >>> import gymnasium as gym, ale_py
    >>> gym.register_envs(ale_py)
    >>> env = gym.make("ALE/Breakout-v5", **atari_make_kwargs(4, 0.25, "emulator"))
    >>> env.observation_space.shape
    (210, 160)
"""

from __future__ import annotations

import numbers

import numpy as np
from torchrl.envs import FlattenObservation, GrayScale, Resize, ToTensorImage, Transform

from torchrl_mirror.envs.linear_resize import LinearResize

__all__ = ["GRAYSCALE_MODES", "V5_FRAME_SKIP", "V5_STICKY_ACTIONS", "atari_make_kwargs",
           "atari_transforms", "check_atari_settings", "check_grayscale",
           "check_sticky_actions"]

GRAYSCALE_MODES = ("emulator", "transform")
V5_FRAME_SKIP = 4  # ALE v5: each agent step repeats the action for 4 emulator frames
V5_STICKY_ACTIONS = 0.25  # ... and repeats the previous action with probability 0.25


def check_grayscale(grayscale: str) -> None:
    """Raise ``ValueError`` naming ``env.grayscale`` unless it is one of GRAYSCALE_MODES."""
    if grayscale not in GRAYSCALE_MODES:
        raise ValueError(f"env.grayscale must be one of {list(GRAYSCALE_MODES)}, "
                         f"got {grayscale!r}")


def _is_number(value, kind: type) -> bool:
    """A ``kind`` (``numbers.Real`` / ``Integral``: Python's and NumPy's) that is no bool."""
    return isinstance(value, kind) and not isinstance(value, bool | np.bool_)


def check_sticky_actions(probability: float,
                         setting: str = "repeat_action_probability") -> float:
    """``probability`` as a float if it is a number in [0, 1] (NaN is not; NumPy scalars
    are numbers), else a ``ValueError`` naming ``setting``. ALE takes any float here
    without a word, NaN and 1.5 included.

    Example:
        >>> check_sticky_actions(0)
        0.0
    """
    if not _is_number(probability, numbers.Real) or not 0 <= float(probability) <= 1:
        raise ValueError(f"{setting} must be a number in [0, 1], got {probability!r}")
    return float(probability)


def check_atari_settings(frame_skip: int, repeat_action_probability: float,
                         image_size: int) -> tuple[int, float, int]:
    """``(frame_skip, repeat_action_probability, image_size)`` as Python numbers if they
    are valid, else a ``ValueError`` naming the first that is not: ``frame_skip`` and
    ``image_size`` integers ≥ 1, ``repeat_action_probability`` in [0, 1]
    (:func:`check_sticky_actions`).

    Example:
        >>> check_atari_settings(4, 0.25, 64)
        (4, 0.25, 64)
    """
    for name, value in (("frame_skip", frame_skip), ("image_size", image_size)):
        if not _is_number(value, numbers.Integral) or value < 1:
            raise ValueError(f"{name} must be an integer ≥ 1, got {value!r}")
    return int(frame_skip), check_sticky_actions(repeat_action_probability), int(image_size)


def atari_make_kwargs(frame_skip: int, repeat_action_probability: float,
                      grayscale: str) -> dict:
    """Keyword arguments of ``gym.make("ALE/...")``: v5's frame skip and sticky actions,
    and ``obs_type="grayscale"`` when the emulator does the grayscale."""
    check_grayscale(grayscale)
    kwargs = {"frameskip": frame_skip, "repeat_action_probability": repeat_action_probability}
    if grayscale == "emulator":
        kwargs["obs_type"] = "grayscale"
    return kwargs


def atari_transforms(image_size: int, grayscale: str) -> list[Transform]:
    """TorchRL transforms from ALE's frames to the flattened ``image_size``² vector.

    ``"emulator"`` frames are [..., H, W] uint8 with no channel dim: one
    ``LinearResize`` scales, resizes and flattens them (the frames of ``ToTensorImage(
    shape_tolerant=True) → Resize → FlattenObservation(-2, -1)`` to float32 rounding,
    ``tests/envs/test_linear_resize.py``). ``"transform"`` frames are [..., H, W, 3] and
    go through TorchRL's transforms as the report describes them.

    Example:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.envs import Compose
        >>> frames = torch.zeros(2, 210, 160, dtype=torch.uint8)  # two emulator frames
        >>> td = Compose(*atari_transforms(64, "emulator"))(
        ...     TensorDict({"observation": frames}, [2]))
        >>> td["observation"].shape
        torch.Size([2, 4096])
    """
    check_grayscale(grayscale)
    keys = {"in_keys": ["observation"]}
    if grayscale == "emulator":
        return [LinearResize(image_size, **keys)]
    return [ToTensorImage(**keys),
            GrayScale(**keys),
            Resize(image_size, image_size, **keys),
            FlattenObservation(-3, -1, **keys)]
