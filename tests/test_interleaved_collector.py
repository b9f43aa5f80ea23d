"""InterleavedCollector against TorchRL's Collector: the same per-copy transitions (a
deterministic policy, groups seeded as one env's copies), the same keys and layout,
nothing in flight between batches, an exact resume, and bad settings named."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs import Transform
from torchrl.envs.utils import ExplorationType, RandomPolicy

from torchrl_mirror.envs import make_env
from torchrl_mirror.models import make_actor
from torchrl_mirror.training import (
    InterleavedCollector,
    collector_state,
    load_collector_state,
    make_env_groups,
)

ATARI = {"backend": "ale_vector", "emulator_threads": 1}
DETERMINISTIC = ExplorationType.DETERMINISTIC


def _reference(env_id: str, num_envs: int, actor, fpb: int, batches: int, **options):
    env = make_env(env_id, num_envs, seed=3, **options)
    collector = Collector(env, actor, frames_per_batch=fpb, total_frames=fpb * batches,
                          exploration_type=DETERMINISTIC, track_traj_ids=False,
                          auto_register_policy_transforms=False)
    out = [batch.clone() for batch in collector]
    collector.shutdown()
    return out


def _actor(env, hidden=(16,), gain=1.0):
    """The recipes' actor; ``gain`` scales its weights, so that its mode action changes
    with small changes of the frame (a Breakout policy that serves the ball)."""
    torch.manual_seed(0)
    actor = make_actor(env.observation_spec["observation"].shape[-1],
                       env.action_spec_unbatched, hidden=hidden)
    with torch.no_grad():
        for parameter in actor.parameters():
            parameter.mul_(gain)
    return actor


@pytest.mark.parametrize(("env_id", "options", "fpb", "gain"), [
    pytest.param("ALE/Breakout-v5", ATARI, 4 * 200, 30.0,  # AleVectorEnv.send: overlapping
                 marks=pytest.mark.slow),  # 12 s on a 2-core AMD EPYC
    ("CartPole-v1", {}, 4 * 64, 1.0),            # a gymnasium env without send: no overlap
])
def test_per_copy_transitions_are_the_collectors(env_id, options, fpb, gain):
    """Two groups of two copies, seeded as one four-copy env's copies, under a
    deterministic policy: every key of every step equals TorchRL's Collector's on the
    four-copy env, episode ends and resets included (Breakout's sticky actions too)."""
    groups = make_env_groups(make_env, env_id, 4, groups=2, seed=3, **options)
    actor = _actor(groups[0], gain=gain)
    reference = _reference(env_id, 4, actor, fpb, 2, **options)
    collector = InterleavedCollector(groups, actor, frames_per_batch=fpb,
                                     total_frames=2 * fpb, exploration_type=DETERMINISTIC)
    batches = list(collector)
    assert len(batches) == 2
    # the policy's float outputs (logits): equal up to rounding on machines whose BLAS
    # takes another kernel for a smaller batch (seen on an AMD EPYC); actions stay exact
    computed = {key for key in actor.out_keys if key != "action"}
    for got, want in zip(batches, reference, strict=True):
        assert got.shape == want.shape == (4, fpb // 4)
        assert set(got.keys(True, True)) == set(want.keys(True, True))
        for key in want.keys(True, True):
            if key in computed:  # one forward over 2 copies, not 4: BLAS may round apart
                torch.testing.assert_close(got[key], want[key], rtol=1e-5, atol=1e-6,
                                           msg=str(key))
            else:  # what the envs return, and the actions, exactly
                assert torch.equal(got[key], want[key]), key
    assert sum(int(b["next", "done"].sum()) for b in batches) >= 1  # resets were crossed
    collector.shutdown()


def test_no_step_is_in_flight_between_batches():
    """On-policy: each batch ends with every group's step received, so the update sees
    the last frames and the next batch acts with the updated policy."""
    groups = make_env_groups(make_env, "ALE/Breakout-v5", 4, groups=2, seed=0, **ATARI)
    collector = InterleavedCollector(groups, _actor(groups[0]), frames_per_batch=32,
                                     total_frames=64)
    for _ in collector:
        assert not any(env.base_env._in_flight for env in groups)
    collector.shutdown()


def test_a_resume_continues_the_same_steps():
    """collector_state after one batch, loaded into a new collector built the same way:
    its next batch equals the original's (gymnasium envs restore exactly)."""
    def build():
        groups = make_env_groups(make_env, "CartPole-v1", 4, groups=2, seed=1)
        return InterleavedCollector(groups, actor, frames_per_batch=64, total_frames=128,
                                    exploration_type=DETERMINISTIC)

    actor = _actor(make_env("CartPole-v1", 1))
    collector = build()
    batches = iter(collector)
    next(batches)
    state = collector_state(collector)
    expected = next(batches)
    resumed = build()
    load_collector_state(resumed, state)
    got = next(iter(resumed))
    for key in expected.keys(True, True):
        assert torch.equal(got[key], expected[key]), key
    with pytest.raises(ValueError, match="the saved collector had 2 env groups, this one "
                                         "has 1"):
        load_collector_state(InterleavedCollector(
            make_env_groups(make_env, "CartPole-v1", 4, groups=1, seed=1), actor,
            frames_per_batch=64, total_frames=64), state)


def test_a_step_in_flight_must_be_received_first():
    env = make_env("ALE/Breakout-v5", 2, seed=0, **ATARI)
    td = env.rand_action(env.reset())
    env.base_env.send(td)
    with pytest.raises(RuntimeError, match="AleVectorEnv.send: a step is already in flight"):
        env.base_env.send(td)
    with pytest.raises(RuntimeError, match="AleVectorEnv.reset: a step sent with send"):
        env.reset()
    assert env.step(td)["next", "observation"].shape == (2, 4096)
    env.reset()  # received: resets again


class _Roll(Transform):
    """An inverse action transform: the env steps the policy's one-hot rolled by one."""

    def __init__(self):
        super().__init__(in_keys_inv=["action"], out_keys_inv=["action"])

    def _inv_apply_transform(self, action):
        return action.roll(1, -1)


def test_inverse_action_transforms_apply_before_the_step_is_sent():
    """A TransformedEnv's inverse transforms act on the action that send() starts, as
    TransformedEnv.step would apply them: the same transitions as TorchRL's Collector."""
    def roll(env):
        env.append_transform(_Roll())  # after RewardSum, in the same TransformedEnv
        return env

    groups = [roll(env) for env in make_env_groups(make_env, "ALE/Breakout-v5", 4, groups=2,
                                                    seed=3, **ATARI)]
    actor = _actor(groups[0], gain=30.0)
    env = roll(make_env("ALE/Breakout-v5", 4, seed=3, **ATARI))
    want = next(iter(Collector(env, actor, frames_per_batch=400, total_frames=400,
                               exploration_type=DETERMINISTIC, track_traj_ids=False,
                               auto_register_policy_transforms=False)))
    got = next(iter(InterleavedCollector(groups, actor, frames_per_batch=400,
                                         total_frames=400, exploration_type=DETERMINISTIC)))
    for key in (("next", "observation"), ("next", "reward"), ("next", "episode_reward")):
        assert torch.equal(got[key], want[key]), key


def test_a_policy_that_returns_a_new_tensordict_keeps_the_carriers_keys():
    """As TorchRL's Collector merges a policy's output into the step it acts on."""
    groups = make_env_groups(make_env, "CartPole-v1", 4, groups=2, seed=0)
    spec = groups[0].full_action_spec

    def policy(td):
        return TensorDict(action=spec.rand()["action"], batch_size=td.batch_size)

    batch = next(iter(InterleavedCollector(groups, policy, frames_per_batch=256,
                                           total_frames=256)))
    assert {"observation", "episode_reward", "done", "action"} <= set(batch.keys())
    ended = batch["next", "done"].squeeze(-1)
    assert ended.any() and (batch["next", "episode_reward"][ended] > 1).all()


def test_a_wrapper_that_forwards_send_is_stepped_without_overlap():
    """GymWrapper forwards attributes to the gymnasium env (AtariVectorEnv has a send of
    its own): only a class that defines send is sent to."""
    from torchrl.envs import GymWrapper

    from torchrl_mirror.envs.ale_vector import v5_vector_settings

    ale_py = pytest.importorskip("ale_py.vector_env")
    groups = [GymWrapper(ale_py.AtariVectorEnv("breakout", 2, num_threads=1,
                                               **v5_vector_settings(4, 0.25, 64)))
              for _ in range(2)]
    batch = next(iter(InterleavedCollector(groups, RandomPolicy(groups[0].full_action_spec),
                                           frames_per_batch=16, total_frames=16)))
    assert batch.shape == (4, 4)


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match=r"make_env_groups: groups=3 \(collector.interleave\) "
                                         "must divide num_envs=4"):
        make_env_groups(make_env, "CartPole-v1", 4, groups=3, seed=0)
    with pytest.raises(ValueError, match=r"groups \(collector.interleave\) must be an integer "
                                         "≥ 1, got 0"):
        make_env_groups(make_env, "CartPole-v1", 4, groups=0, seed=0)
    groups = make_env_groups(make_env, "CartPole-v1", 4, groups=2, seed=0)
    actor = _actor(groups[0])
    for fpb in (10, 0):
        with pytest.raises(ValueError, match=f"collector.frames_per_batch={fpb} must be a "
                                             "positive multiple of env.num_envs=4"):
            InterleavedCollector(groups, actor, frames_per_batch=fpb, total_frames=10)
    with pytest.raises(ValueError, match=r"collector.total_frames must be ≥ 1 \(or -1: "
                                         r"endless\), got -2"):
        InterleavedCollector(groups, actor, frames_per_batch=8, total_frames=-2)
    with pytest.raises(ValueError, match="env_groups must be a non-empty list of envs, got "
                                         "TransformedEnv"):
        InterleavedCollector(groups[0], actor, frames_per_batch=8, total_frames=8)
    endless = iter(InterleavedCollector(groups, actor, frames_per_batch=8, total_frames=-1))
    assert [next(endless).shape for _ in range(3)] == [(4, 2)] * 3
    unseeded = make_env_groups(make_env, "CartPole-v1", 4, groups=2, seed=None)
    assert len(unseeded) == 2
