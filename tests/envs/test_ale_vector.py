"""env.backend=ale_vector (ale-py's C++ AtariVectorEnv) against the gymnasium backend:
the same specs and policy, the same emulator frames, close resized frames, correct
episode boundaries, and a state that says it cannot be restored."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from torchrl.envs.utils import step_mdp

from torchrl_mirror.envs import env_state, load_env_state, make_env
from torchrl_mirror.envs.ale_vector import (
    NOT_RESTORABLE,
    AleVectorEnv,
    ale_game,
    emulator_threads,
    v5_vector_settings,
)
from torchrl_mirror.envs.snapshot import is_restorable
from torchrl_mirror.models import make_actor

ale_py = pytest.importorskip("ale_py")
from ale_py.vector_env import AtariVectorEnv  # noqa: E402

BREAKOUT = "ALE/Breakout-v5"


def _pair(num_envs: int, sticky: float = 0.0, seed: int = 0):
    """(ale_vector env, gymnasium env), both with sticky actions ``sticky``."""
    kw = {"seed": seed, "repeat_action_probability": sticky}
    return (make_env(BREAKOUT, num_envs, backend="ale_vector", emulator_threads=1, **kw),
            make_env(BREAKOUT, num_envs, **kw))


def _lockstep(a, b, td_a, td_b, generator):
    """One step of envs ``a`` and ``b`` with the same random one-hot action (drawn from
    ``generator``), finished copies reset as a collector does: (out_a, td_a, out_b, td_b)."""
    n, k = td_a.batch_size[0], a.action_spec.shape[-1]
    action = torch.nn.functional.one_hot(torch.randint(k, (n,), generator=generator), k)
    td_a["action"], td_b["action"] = action, action.clone()
    out_a, td_a = a.step_and_maybe_reset(td_a)
    out_b, td_b = b.step_and_maybe_reset(td_b)
    return out_a, td_a, out_b, td_b


def test_the_specs_and_the_reports_policy_are_the_gymnasium_backends():
    native, gymnasium = _pair(2, sticky=0.25)
    assert native.observation_spec == gymnasium.observation_spec
    assert native.action_spec == gymnasium.action_spec  # one-hot over Breakout's 4 actions
    assert native.full_done_spec == gymnasium.full_done_spec
    assert native.full_reward_spec == gymnasium.full_reward_spec
    actor = make_actor(4096, native.action_spec_unbatched, hidden=(64,))
    assert sum(p.numel() for p in actor.parameters()) == 262_468
    assert native.rollout(3, actor)["next", "observation"].shape == (2, 3, 4096)


def test_v5_settings_give_the_gymnasium_emulator_frame_for_frame():
    """With sticky actions off, the unresized grayscale frames and the rewards of
    AtariVectorEnv under v5_vector_settings equal gym.make('ALE/Breakout-v5')'s: no no-op
    starts, no FIRE reset, no max-pooling, one frame, frame skip 4."""
    settings = {**v5_vector_settings(4, 0.0, 64), "img_height": 210, "img_width": 160}
    native = AtariVectorEnv("breakout", 1, num_threads=1, **settings)
    gym.register_envs(ale_py)
    single = gym.make(BREAKOUT, repeat_action_probability=0.0, obs_type="grayscale")
    frame, _ = native.reset(seed=3)
    expected, _ = single.reset(seed=3)
    actions = np.random.default_rng(0).integers(4, size=150)
    for action in actions:
        np.testing.assert_array_equal(frame[0, 0], expected)
        frame, reward, terminated, *_ = native.step(np.array([action]))
        expected, expected_reward, expected_terminated, *_ = single.step(int(action))
        assert reward[0] == expected_reward and terminated[0] == expected_terminated
        if expected_terminated:
            break
    # the same settings with no-op starts or a FIRE reset would not match from the reset
    assert v5_vector_settings(4, 0.25, 64)["noop_max"] == 0


def test_resized_frames_agree_with_the_torchrl_pipeline_within_the_kernel_difference():
    """ale-py's C++ resize against TorchRL's antialiased bilinear Resize (the
    gymnasium backend), on the same emulator frames: measured 0.007 mean and 0.12 max."""
    native, gymnasium = _pair(2)
    td_n, td_g = native.reset(), gymnasium.reset()
    generator = torch.Generator().manual_seed(0)
    means, maxima = [], []
    for _ in range(60):
        out_n, td_n, out_g, td_g = _lockstep(native, gymnasium, td_n, td_g, generator)
        diff = (out_n["next", "observation"] - out_g["next", "observation"]).abs()
        means.append(diff.mean().item())
        maxima.append(diff.max().item())
        torch.testing.assert_close(out_n["next", "reward"], out_g["next", "reward"])
        torch.testing.assert_close(out_n["next", "done"], out_g["next", "done"])
    assert np.mean(means) < 0.015 and max(maxima) < 0.2
    assert max(maxima) > 0.01  # the kernels do differ: this compares two resizes


def test_an_episode_ends_with_its_last_frame_and_the_next_step_starts_a_new_one():
    """SameStep autoreset in AleVectorEnv: at done, ('next', 'observation') is the last
    frame of the episode (as on the gymnasium backend, which never autoresets), the next
    step acts from the game's reset frame, and episode_reward sums the episode."""
    native, gymnasium = _pair(2)
    td_n, td_g = native.reset(), gymnasium.reset()
    start = td_n["observation"][0].clone()
    generator = torch.Generator().manual_seed(1)
    total = torch.zeros(2)
    ended = 0
    for _ in range(2000):
        out_n, td_n, out_g, td_g = _lockstep(native, gymnasium, td_n, td_g, generator)
        total += out_n["next", "reward"].squeeze(-1)
        done = out_n["next", "done"].squeeze(-1)
        assert torch.equal(done, out_g["next", "done"].squeeze(-1))
        for i in done.nonzero().flatten().tolist():
            last = out_n["next", "observation"][i]
            assert (last - out_g["next", "observation"][i]).abs().mean() < 0.015
            assert not torch.equal(last, start)  # not the reset frame: no fake transition
            torch.testing.assert_close(td_n["observation"][i], start)  # then a new episode
            assert out_n["next", "episode_reward"][i].item() == pytest.approx(total[i].item())
            total[i] = 0
            ended += 1
        if ended >= 2:
            break
    assert ended >= 2


def _gym_wrapped(num_envs: int, seed: int):
    """The same AtariVectorEnv under TorchRL's GymWrapper and transforms (the backend
    before AleVectorEnv): the reference AleVectorEnv must reproduce."""
    from torchrl.envs import (
        ExcludeTransform,
        FlattenObservation,
        GymWrapper,
        RewardSum,
    )

    from torchrl_mirror.envs import LinearResize

    vector = AtariVectorEnv("breakout", num_envs, num_threads=1,
                            **v5_vector_settings(4, 0.25, 64))
    env = GymWrapper(vector, device="cpu")  # SameStep: wrapped with VecGymEnvTransform
    keys = {"in_keys": ["observation"]}
    for transform in (ExcludeTransform("env_id", "lives", "frame_number",
                                       "episode_frame_number"),
                      LinearResize(64, flatten=False, **keys),
                      FlattenObservation(-3, -1, **keys), RewardSum()):
        env.append_transform(transform)
    env.set_seed(seed)
    return env


@pytest.mark.slow  # 9-20 s: keeps the fast tier under 5 minutes on slower machines
def test_ale_vector_env_gives_gymwrappers_transitions_bit_for_bit():
    """With sticky actions on and the same seed, every observation, reward, done flag and
    episode return along 1,500 collector-style steps (about 15 episodes ending, reset by
    mask) equals GymWrapper's over the same AtariVectorEnv."""
    native = make_env(BREAKOUT, 3, seed=4, backend="ale_vector", emulator_threads=1)
    reference = _gym_wrapped(3, seed=4)
    assert native.full_observation_spec == reference.full_observation_spec
    assert native.full_action_spec == reference.full_action_spec
    assert native.full_done_spec == reference.full_done_spec
    td_n, td_r = native.reset(), reference.reset()
    generator = torch.Generator().manual_seed(2)
    ended = 0
    for step in range(1500):
        out_n, td_n, out_r, td_r = _lockstep(native, reference, td_n, td_r, generator)
        for key in (("next", "observation"), ("next", "reward"), ("next", "done"),
                    ("next", "terminated"), ("next", "truncated"), ("next", "episode_reward")):
            assert torch.equal(out_n[key], out_r[key]), (step, key)
        assert torch.equal(td_n["observation"], td_r["observation"]), step
        ended += int(out_n["next", "done"].sum())
    assert ended >= 5


def test_a_reset_mask_resets_only_the_copies_it_names():
    """A partial reset of a copy that did not end (here before any copy has ended) resets
    that copy's emulator to its reset frame and leaves the others' emulators alone: after
    it, the other copy goes on step for step as in an env that was not reset."""
    env, twin = (make_env(BREAKOUT, 2, seed=0, backend="ale_vector", emulator_threads=1,
                          repeat_action_probability=0.0) for _ in range(2))
    start = env.reset()["observation"].clone()
    twin.reset()
    generator = torch.Generator().manual_seed(5)
    td, td_twin = env.reset(), twin.reset()
    for _ in range(40):
        _, td, _, td_twin = _lockstep(env, twin, td, td_twin, generator)
    assert not torch.equal(td["observation"][1], start[1])
    partial = td.clone()
    partial["_reset"] = torch.tensor([[False], [True]])
    td = env.reset(partial)
    assert torch.equal(td["observation"][0], td_twin["observation"][0])
    torch.testing.assert_close(td["observation"][1], start[1])  # Breakout's reset frame
    for _ in range(30):
        out, td, out_twin, td_twin = _lockstep(env, twin, td, td_twin, generator)
        assert torch.equal(out["next", "observation"][0], out_twin["next", "observation"][0])
    assert env.reset()["observation"].shape == (2, 4096)


def test_bounds_normalization_goes_before_the_reward_sum():
    env = make_env(BREAKOUT, 2, seed=0, backend="ale_vector", emulator_threads=1,
                   normalize="bounds")
    observation = env.rollout(3)["next", "observation"]
    assert observation.min() >= -1 and observation.max() <= 1
    assert type(env.transform[-1]).__name__ == "RewardSum"


def test_the_frame_size_must_be_the_emulators():
    vector = AtariVectorEnv("breakout", 1, num_threads=1, **v5_vector_settings(4, 0.25, 84))
    with pytest.raises(ValueError, match=r"AleVectorEnv: image_size=64 but the AtariVectorEnv "
                                         r"renders \(1, 84, 84\) frames"):
        AleVectorEnv(vector, image_size=64)


def test_ale_vector_env_needs_the_same_step_autoreset():
    vector = AtariVectorEnv("breakout", 1, num_threads=1,
                            **{**v5_vector_settings(4, 0.25, 64), "autoreset_mode": "NextStep"})
    with pytest.raises(ValueError, match="AleVectorEnv: the AtariVectorEnv must autoreset "
                                         "SameStep"):
        AleVectorEnv(vector, image_size=64)


def test_the_state_says_the_emulators_cannot_be_restored():
    native = make_env(BREAKOUT, 2, seed=0, backend="ale_vector", emulator_threads=1)
    td = native.rollout(5, break_when_any_done=False)
    state = env_state(native)
    assert not is_restorable(state) and NOT_RESTORABLE in str(state)
    load_env_state(native, state)  # a no-op: the emulators go on
    after = native.rand_step(step_mdp(td[:, -1]))
    assert after["next", "observation"].shape == (2, 4096)
    assert is_restorable(env_state(make_env("CartPole-v1", 2, seed=0)))


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match=r"env.backend must be one of \['gymnasium', "
                                         r"'ale_vector'\], got 'envpool'"):
        make_env(BREAKOUT, 2, backend="envpool")
    with pytest.raises(ValueError, match="env.backend=ale_vector serves ALE ids"):
        make_env("CartPole-v1", 2, backend="ale_vector")
    with pytest.raises(ValueError, match="env.grayscale must be 'emulator', got 'transform'"):
        make_env(BREAKOUT, 2, backend="ale_vector", grayscale="transform")
    with pytest.raises(ValueError, match=r"env.emulator_threads must be an integer ≥ 0 "
                                         r"\(0: one per core but one\), got -1"):
        emulator_threads(-1, 4)
    assert emulator_threads(3, 8) == 3 and 1 <= emulator_threads(0, 2) <= 2
    assert ale_game("ALE/SpaceInvaders-v5") == "space_invaders"


STICKY = "repeat_action_probability must be a number in [0, 1], got "


@pytest.mark.parametrize("backend", ["gymnasium", "ale_vector"])
@pytest.mark.parametrize(("setting", "value", "message"), [
    ("repeat_action_probability", float("nan"), STICKY + "nan"),
    ("repeat_action_probability", 1.5, STICKY + "1.5"),
    ("repeat_action_probability", -0.1, STICKY + "-0.1"),
    ("repeat_action_probability", True, STICKY + "True"),
    ("repeat_action_probability", "0.25", STICKY + "'0.25'"),
    ("repeat_action_probability", np.float32("nan"), STICKY + "np.float32(nan)"),
    ("frame_skip", 0, "frame_skip must be an integer ≥ 1, got 0"),
    ("frame_skip", 2.5, "frame_skip must be an integer ≥ 1, got 2.5"),
    ("frame_skip", np.bool_(True), "frame_skip must be an integer ≥ 1, got np.True_"),
    ("image_size", 0, "image_size must be an integer ≥ 1, got 0"),
])
def test_ale_settings_that_ale_would_take_or_misname_are_refused(backend, setting, value,
                                                                  message):
    # ALE itself takes any sticky-action float (NaN, 1.5) without a word, and names a bad
    # frame skip "frameskip" in its own exception class: make_env refuses both first
    with pytest.raises(ValueError) as refused:
        make_env(BREAKOUT, 2, backend=backend, emulator_threads=1, **{setting: value})
    assert str(refused.value) == message


@pytest.mark.parametrize("backend", ["gymnasium", "ale_vector"])
def test_numpy_numbers_are_numbers_to_the_ale_settings(backend):
    # np.float32 is no float and np.int64 no int, but both are numbers: the same env
    ours = make_env(BREAKOUT, 2, seed=3, backend=backend, emulator_threads=1,
                    frame_skip=np.int64(4), repeat_action_probability=np.float32(0.0),
                    image_size=np.int32(64))
    plain = make_env(BREAKOUT, 2, seed=3, backend=backend, emulator_threads=1,
                     frame_skip=4, repeat_action_probability=0.0, image_size=64)
    torch.manual_seed(0)
    first = ours.rollout(20, break_when_any_done=False)
    torch.manual_seed(0)
    second = plain.rollout(20, break_when_any_done=False)
    assert torch.equal(first["next", "observation"], second["next", "observation"])
    ours.close()
    plain.close()


def test_non_ale_ids_check_the_ale_settings_too():
    # they ignore the values, but a NaN is refused whichever id it comes with
    with pytest.raises(ValueError, match=r"^repeat_action_probability must be a number in "
                                         r"\[0, 1\], got nan$"):
        make_env("CartPole-v1", 2, repeat_action_probability=float("nan"))
    env = make_env("CartPole-v1", 2, seed=0, repeat_action_probability=0.0, frame_skip=1)
    assert env.rollout(3)["next", "observation"].shape == (2, 3, 4)
