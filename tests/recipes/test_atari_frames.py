"""The report's 64×64 grayscale Atari frames, built by the emulator or by TorchRL's
GrayScale: the same observations, the same spec."""

import numpy as np
import pytest
import torch

from torchrl_mirror.envs import make_env
from torchrl_mirror.envs.atari import atari_make_kwargs, atari_transforms

pytestmark = pytest.mark.slow  # Atari emulators: slow tier


def frames(grayscale: str, actions: list[int]) -> torch.Tensor:
    """The observations of one Breakout copy (no sticky actions) under fixed actions."""
    env = make_env("ALE/Breakout-v5", 1, seed=3, grayscale=grayscale,
                   repeat_action_probability=0.0)
    td = env.reset()
    seen = [td["observation"][0]]
    for a in actions:
        td["action"] = torch.nn.functional.one_hot(torch.tensor([a]), 4)
        step, td = env.step_and_maybe_reset(td)
        seen.append(step["next", "observation"][0])
    return torch.stack(seen)


def test_emulator_and_transform_grayscale_give_the_same_frames_to_half_a_grey_level():
    actions = [1, 2, 2, 3, 3, 1, 0, 2, 3, 1] * 6  # FIRE serves; the ball and paddle move
    emulator, transform = frames("emulator", actions), frames("transform", actions)
    assert emulator.shape == transform.shape == (len(actions) + 1, 64 * 64)
    assert emulator.dtype == transform.dtype == torch.float32
    assert emulator.min() >= 0.0 and emulator.max() <= 1.0
    # ALE rounds ITU-R 601 luma to uint8 before the resize; TorchRL's GrayScale does not
    gap = (emulator - transform).abs().max() * 255
    assert 0 < gap < 0.5  # not the same code path (the rounding shows), yet the same frames
    assert (emulator[1:] - emulator[:-1]).abs().sum() > 0  # the frames are not constant


@pytest.mark.parametrize("grayscale,raw_shape", [("emulator", (2, 210, 160)),
                                                 ("transform", (2, 210, 160, 3))])
def test_both_modes_declare_the_observation_they_produce(grayscale, raw_shape):
    env = make_env("ALE/Breakout-v5", 2, seed=0, grayscale=grayscale)
    assert env.base_env.observation_spec["observation"].shape == raw_shape  # ALE's frames
    spec = env.observation_spec["observation"]
    assert spec.shape == (2, 4096) and spec.dtype == torch.float32
    assert spec.is_in(env.reset()["observation"])


def test_emulator_mode_asks_ale_for_grayscale_frames_and_keeps_v5_settings():
    import ale_py
    import gymnasium as gym

    gym.register_envs(ale_py)
    kwargs = atari_make_kwargs(4, 0.25, "emulator")
    assert kwargs == {"frameskip": 4, "repeat_action_probability": 0.25, "obs_type": "grayscale"}
    raw, _ = gym.make("ALE/Breakout-v5", **kwargs).reset(seed=0)
    assert raw.shape == (210, 160) and raw.dtype == np.uint8
    assert "obs_type" not in atari_make_kwargs(4, 0.25, "transform")
    assert [type(t).__name__ for t in atari_transforms(64, "emulator")] == ["LinearResize"]


@pytest.mark.parametrize("bad", ["color", "rgb", ""])
def test_an_unknown_grayscale_mode_is_refused_by_name(bad):
    with pytest.raises(ValueError, match=r"env.grayscale must be one of \['emulator', "
                                         rf"'transform'\], got '{bad}'"):
        make_env("ALE/Breakout-v5", 1, grayscale=bad)


def test_resuming_on_other_frames_or_another_env_is_refused():
    from omegaconf import OmegaConf

    from torchrl_mirror.training import ConfigError, check_same_env

    cfg = OmegaConf.create({"env": {"id": "ALE/Breakout-v5", "grayscale": "emulator"}})
    check_same_env({"config": {"env": {"id": "ALE/Breakout-v5", "grayscale": "emulator"}}}, cfg)
    refused = (r"^checkpoint.resume: the checkpoint was trained with env.grayscale=transform, "
               r"this run has env.grayscale=emulator \(add env.grayscale=transform\)$")
    with pytest.raises(ConfigError, match=refused):
        check_same_env({"config": {"env": {"id": "ALE/Breakout-v5"}}}, cfg)  # before the key
    with pytest.raises(ConfigError, match="trained on env.id=ALE/Pong-v5, this run has env.id="
                                          "ALE/Breakout-v5"):
        check_same_env({"config": {"env": {"id": "ALE/Pong-v5", "grayscale": "emulator"}}}, cfg)
    cartpole = OmegaConf.create({"env": {"id": "CartPole-v1", "grayscale": "transform"}})
    check_same_env({"config": {"env": {"id": "CartPole-v1"}}}, cartpole)  # frames: ALE only
