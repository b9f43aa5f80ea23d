"""LinearResize is TorchRL's ToTensorImage → Resize → FlattenObservation, as two matmuls."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import Compose, FlattenObservation, Resize, ToTensorImage

from torchrl_mirror.envs import make_env
from torchrl_mirror.envs.linear_resize import LinearResize, interpolation_weights


def torchrl_chain(h: int, w: int, flatten: bool = True) -> Compose:
    chain = [ToTensorImage(shape_tolerant=True, in_keys=["observation"]),
             Resize(h, w, in_keys=["observation"])]
    if flatten:
        chain.append(FlattenObservation(-2, -1, in_keys=["observation"]))
    return Compose(*chain)


@pytest.mark.parametrize("batch,size,frame", [((8,), 64, (210, 160)), ((2, 3), 64, (210, 160)),
                                              ((4,), (32, 48), (100, 90)), ((1,), 16, (16, 40))])
def test_frames_equal_torchrl_resize_to_float_rounding(batch, size, frame):
    gen = torch.Generator().manual_seed(0)
    frames = torch.randint(0, 256, (*batch, *frame), dtype=torch.uint8, generator=gen)
    h, w = (size, size) if isinstance(size, int) else size
    for flatten in (True, False):
        ours = LinearResize(size, flatten=flatten)(TensorDict({"observation": frames}, batch))
        ref = torchrl_chain(h, w, flatten)(TensorDict({"observation": frames}, batch))
        assert ours["observation"].shape == ref["observation"].shape
        assert ours["observation"].dtype == torch.float32
        assert (ours["observation"] - ref["observation"]).abs().max() < 1e-6


def test_interpolation_weights_are_a_non_negative_partition_of_unity():
    for n_in, n_out in [(210, 64), (160, 64), (7, 7), (5, 11)]:
        weights = interpolation_weights(n_in, n_out)
        assert weights.shape == (n_in, n_out) and weights.dtype == torch.float64
        assert (weights >= 0).all()
        torch.testing.assert_close(weights.sum(0), torch.ones(n_out, dtype=torch.float64),
                                   atol=1e-12, rtol=0)
    torch.testing.assert_close(interpolation_weights(9, 9), torch.eye(9, dtype=torch.float64))


@pytest.mark.slow
def test_breakout_observations_equal_the_torchrl_chain_on_reset_and_step():
    from gymnasium.vector import AutoresetMode, SyncVectorEnv
    from torchrl.envs import GymWrapper, RewardSum, TransformedEnv

    from torchrl_mirror.envs.atari import atari_make_kwargs
    from torchrl_mirror.envs.gym import _single

    ours = make_env("ALE/Breakout-v5", 2, seed=5, repeat_action_probability=0.0)
    vector = SyncVectorEnv([_single("ALE/Breakout-v5", atari_make_kwargs(4, 0.0, "emulator"))]
                           * 2, autoreset_mode=AutoresetMode.DISABLED)
    ref = TransformedEnv(GymWrapper(vector), Compose(*torchrl_chain(64, 64), RewardSum()))
    ref.set_seed(5)
    a, b = ours.reset(), ref.reset()
    assert (a["observation"] - b["observation"]).abs().max() < 1e-6
    for step in range(40):
        action = torch.nn.functional.one_hot(torch.tensor([1, step % 4]), 4)
        a["action"], b["action"] = action, action.clone()
        sa, a = ours.step_and_maybe_reset(a)
        sb, b = ref.step_and_maybe_reset(b)
        assert (sa["next", "observation"] - sb["next", "observation"]).abs().max() < 1e-6
    assert (sa["next", "observation"] - a["observation"]).abs().max() == 0  # no reset: the same
    spec = ours.observation_spec["observation"]
    assert spec.shape == (2, 4096) and spec.dtype == torch.float32
    assert spec.space.low.min() == 0 and abs(spec.space.high.max().item() - 1) < 1e-6
    assert spec.is_in(sa["next", "observation"])


@pytest.mark.parametrize("size", [0, (64, 0), (-1, 3)])
def test_a_size_below_one_is_refused(size):
    with pytest.raises(ValueError, match=r"LinearResize: size must be ≥ 1, got"):
        LinearResize(size)


def test_an_image_without_two_dims_is_refused_by_shape():
    with pytest.raises(ValueError, match=r"expected \[\.\.\., H, W\] images, got shape \(7,\)"):
        LinearResize(4)(TensorDict({"observation": torch.zeros(7)}, []))


def test_float_frames_are_not_rescaled_as_torchrl_does_not():
    frames = torch.rand(3, 50, 40, generator=torch.Generator().manual_seed(1))
    ours = LinearResize(16)(TensorDict({"observation": frames}, [3]))["observation"]
    ref = torchrl_chain(16, 16)(TensorDict({"observation": frames}, [3]))["observation"]
    assert (ours - ref).abs().max() < 1e-6 and ours.max() > 0.5  # in [0, 1], not / 255
    doubled = LinearResize(16, scale=2.0)(TensorDict({"observation": frames}, [3]))
    assert (doubled["observation"] - 2 * ref).abs().max() < 1e-5


def test_nested_keys_other_out_keys_and_their_spec():
    from torchrl.data import Composite, UnboundedDiscrete

    resize = LinearResize((6, 5), in_keys=[("pixels", "gray")], out_keys=["small"])
    frames = torch.randint(0, 256, (4, 30, 20), dtype=torch.uint8)
    td = resize(TensorDict({"pixels": {"gray": frames}}, [4]))
    assert td["small"].shape == (4, 30) and td["pixels", "gray"] is frames  # input kept
    spec = Composite(pixels=Composite(gray=UnboundedDiscrete(shape=(4, 30, 20),
                                                            dtype=torch.uint8), shape=(4,)),
                     shape=(4,))
    out = resize.transform_observation_spec(spec.clone())
    assert out["small"].shape == (4, 30) and out["small"].dtype == torch.float32
    assert out["small"].is_in(td["small"])
    assert out["pixels", "gray"].shape == (4, 30, 20)  # the source spec is left alone


def test_a_reset_without_the_image_passes_through_as_with_torchrl_resize():
    resize = LinearResize(4)
    td = TensorDict({"other": torch.zeros(2)}, [2])
    assert resize._reset(td, td.clone()).keys() == td.keys()
    assert resize.missing_tolerance is False  # restored after the reset
    with pytest.raises(KeyError):
        resize(TensorDict({"other": torch.zeros(2)}, [2]))  # a step still needs the image


def test_a_pickled_copy_drops_the_weight_cache_and_resizes_alike():
    import pickle

    resize = LinearResize(8)
    frames = torch.randint(0, 256, (2, 24, 24), dtype=torch.uint8)
    before = resize(TensorDict({"observation": frames}, [2]))["observation"]
    copy = pickle.loads(pickle.dumps(resize))
    assert resize._weights and not copy._weights
    assert torch.equal(copy(TensorDict({"observation": frames}, [2]))["observation"], before)


@pytest.mark.slow
def test_the_breakout_env_passes_torchrls_spec_check():
    from torchrl.envs.utils import check_env_specs

    check_env_specs(make_env("ALE/Breakout-v5", 2, seed=0), seed=0)
