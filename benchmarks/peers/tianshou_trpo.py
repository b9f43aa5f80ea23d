"""Tianshou 2.0 TRPO with the settings of its own test (test/continuous/test_trpo.py),
under the protocol.

    python benchmarks/peers/tianshou_trpo.py --env CartPole-v1 --seed 0 --frames 100000 --out r.json

Settings: 16 training envs, 2048 steps per collect, 2 passes over the whole batch, tanh
MLP [64, 64] actor and critic with orthogonal init, critic Adam lr 1e-3 × 5 iterations,
GAE λ 0.95, return scaling and advantage normalization on, max_kl 0.005, backtracking ×0.8
up to 10 times. The test tunes γ = 0.95 for Pendulum-v1; on the discrete envs we use
γ = 0.99 (CartPole's 500-step episodes need the longer horizon). Needs the ``bench``
extra (tianshou). torchrl_mirror never imports this file.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from common import ProtocolClock, package_versions, parse_args, write_result
from tianshou.algorithm import TRPO
from tianshou.algorithm.modelfree.reinforce import DiscreteActorPolicy, ProbabilisticActorPolicy
from tianshou.algorithm.optim import AdamOptimizerFactory
from tianshou.data import Collector, CollectStats, VectorReplayBuffer
from tianshou.env import DummyVectorEnv
from tianshou.utils.net.common import Net
from tianshou.utils.net.continuous import ContinuousActorProbabilistic, ContinuousCritic
from tianshou.utils.net.discrete import DiscreteActor, DiscreteCritic
from tianshou.utils.torch_utils import policy_within_training_step
from torch import nn
from torch.distributions import Independent, Normal

SETTINGS = dict(num_training_envs=16, collect_steps=2048, repeat=2, batch_size=99999,
                buffer_size=50000, hidden=[64, 64], lr=1e-3, gae_lambda=0.95,
                return_scaling=True, advantage_normalization=True, optim_critic_iters=5,
                max_kl=0.005, backtrack_coeff=0.8, max_backtracks=10)
GAMMA = {"Pendulum-v1": 0.95}  # the test's value; 0.99 elsewhere


def build(env: gym.Env):
    s = SETTINGS
    obs_shape = env.observation_space.shape

    def net():
        return Net(state_shape=obs_shape, hidden_sizes=s["hidden"], activation=nn.Tanh)

    if isinstance(env.action_space, gym.spaces.Discrete):
        actor = DiscreteActor(preprocess_net=net(), action_shape=env.action_space.n,
                              softmax_output=False)
        critic = DiscreteCritic(preprocess_net=net())
        policy = DiscreteActorPolicy(actor=actor, action_space=env.action_space,
                                     deterministic_eval=True)
    else:
        actor = ContinuousActorProbabilistic(preprocess_net=net(),
                                             action_shape=env.action_space.shape,
                                             unbounded=True)
        critic = ContinuousCritic(preprocess_net=net())

        def dist(loc_scale):
            loc, scale = loc_scale
            return Independent(Normal(loc, scale), 1)

        policy = ProbabilisticActorPolicy(actor=actor, dist_fn=dist,
                                          action_space=env.action_space,
                                          deterministic_eval=True)
    for m in list(actor.modules()) + list(critic.modules()):
        if isinstance(m, nn.Linear):
            nn.init.orthogonal_(m.weight)
            nn.init.zeros_(m.bias)
    return policy, critic


def main() -> None:
    args = parse_args(__doc__.splitlines()[0])
    torch.set_num_threads(1)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    s = SETTINGS
    training_envs = DummyVectorEnv([lambda: gym.make(args.env)
                                    for _ in range(s["num_training_envs"])])
    training_envs.seed(args.seed)
    policy, critic = build(gym.make(args.env))
    gamma = GAMMA.get(args.env, 0.99)
    algorithm = TRPO(policy=policy, critic=critic, optim=AdamOptimizerFactory(lr=s["lr"]),
                     gamma=gamma, return_scaling=s["return_scaling"],
                     advantage_normalization=s["advantage_normalization"],
                     gae_lambda=s["gae_lambda"], optim_critic_iters=s["optim_critic_iters"],
                     max_kl=s["max_kl"], backtrack_coeff=s["backtrack_coeff"],
                     max_backtracks=s["max_backtracks"])
    collector = Collector[CollectStats](
        algorithm, training_envs,
        VectorReplayBuffer(s["buffer_size"], s["num_training_envs"]))
    collector.reset()

    @torch.no_grad()
    def act(obs):
        return policy.compute_action(obs)

    clock = ProtocolClock(act, args.env, args.seed, args.interval, args.episodes)
    frames = 0
    clock.maybe_evaluate(frames)
    while frames < args.frames:
        with policy_within_training_step(policy):
            frames += collector.collect(n_step=s["collect_steps"]).n_collected_steps
            algorithm.update(buffer=collector.buffer, batch_size=s["batch_size"],
                             repeat=s["repeat"])
        collector.reset_buffer(keep_statistics=True)
        clock.maybe_evaluate(frames)
    wall = clock.finish(frames)
    write_result(args.out, library="tianshou", algorithm="TRPO (its test settings)",
                 env=args.env, seed=args.seed, frames=frames, wall_s=wall, curve=clock.curve,
                 settings={**s, "gamma": gamma},
                 versions=package_versions("tianshou", "torch", "gymnasium"))


if __name__ == "__main__":
    main()
