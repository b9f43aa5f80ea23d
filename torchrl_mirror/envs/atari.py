r"""The seed's Atari observation (§4.2.3): a 64×64 grayscale frame, flattened to a
4096-vector in [0, 1], built in one of two ways (``grayscale=``):

- ``"emulator"`` (the recipes' default): ALE renders grayscale itself
  (``obs_type="grayscale"``: each pixel is the luminance of its NTSC palette colour, so
  no RGB frame is ever built). TorchRL's ``ToTensorImage`` (scale to [0, 1]) →
  ``Resize(64, 64)`` → ``FlattenObservation`` finish it.
- ``"transform"``: ALE's RGB frames through TorchRL's ``ToTensorImage`` → ``GrayScale``
  → ``Resize(64, 64)`` → ``FlattenObservation``, the seed's description word for word.

The two agree to within half a grey level: ALE uses the luminance weights of ITU-R 601
(0.299, 0.587, 0.114), the same as torchvision's ``rgb_to_grayscale`` (0.2989, 0.587,
0.114), but rounds to uint8 before the resize. ``tests/recipes/test_atari_frames.py``
checks the agreement along a Breakout rollout. ``"emulator"`` is the cheaper one: on
Breakout it skips building, converting and scaling three colour channels
(``benchmarks/collection_ceiling.py`` measures both).

Example:
    >>> import gymnasium as gym, ale_py
    >>> gym.register_envs(ale_py)
    >>> env = gym.make("ALE/Breakout-v5", **atari_make_kwargs(4, 0.25, "emulator"))
    >>> env.observation_space.shape
    (210, 160)
"""

from __future__ import annotations

from torchrl.envs import FlattenObservation, GrayScale, Resize, ToTensorImage, Transform

__all__ = ["GRAYSCALE_MODES", "atari_make_kwargs", "atari_transforms", "check_grayscale"]

GRAYSCALE_MODES = ("emulator", "transform")


def check_grayscale(grayscale: str) -> None:
    """Raise ``ValueError`` naming ``env.grayscale`` unless it is one of GRAYSCALE_MODES."""
    if grayscale not in GRAYSCALE_MODES:
        raise ValueError(f"env.grayscale must be one of {list(GRAYSCALE_MODES)}, "
                         f"got {grayscale!r}")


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

    ``"emulator"`` frames are [..., H, W] uint8 with no channel dim: ``ToTensorImage``
    with ``shape_tolerant=True`` only scales them (its last dim is not 3, so nothing is
    permuted), ``Resize`` treats the leading dims as channels, and the flatten takes the
    last two dims. ``"transform"`` frames are [..., H, W, 3].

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
        return [ToTensorImage(shape_tolerant=True, **keys),
                Resize(image_size, image_size, **keys),
                FlattenObservation(-2, -1, **keys)]
    return [ToTensorImage(**keys),
            GrayScale(**keys),
            Resize(image_size, image_size, **keys),
            FlattenObservation(-3, -1, **keys)]
