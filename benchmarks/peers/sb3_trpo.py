"""sb3-contrib TRPO with rl-zoo's CartPole-v1 settings, under the benchmark protocol.

    python benchmarks/peers/sb3_trpo.py --seed 0 --frames 100000 --out run.json

Needs the ``bench`` extra (sb3-contrib). torchrl_mirror never imports this file.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch
from sb3_contrib import TRPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

ZOO = {  # rl-zoo hyperparams/trpo.yml, CartPole-v1
    "CartPole-v1": dict(n_envs=2, n_steps=512, batch_size=512, cg_damping=1e-3,
                        gae_lambda=0.98, gamma=0.99, learning_rate=1e-3,
                        n_critic_updates=20),
}


def evaluate(model, env_id: str, seed: int, episodes: int) -> float:
    returns = []
    for i in range(episodes):
        env = gym.make(env_id)
        obs, _ = env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, r, terminated, truncated, _ = env.step(action)
            total += r
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


class ProtocolEval(BaseCallback):
    def __init__(self, env_id, seed, interval, episodes):
        super().__init__()
        self.env_id, self.seed, self.interval, self.episodes = env_id, seed, interval, episodes
        self.curve, self.next_eval, self.eval_seconds = [], interval, 0.0

    def _on_training_start(self) -> None:
        if self.curve:  # learn() is called once per rollout; evaluate at frame 0 once
            return
        start = time.perf_counter()
        self.curve.append((0, evaluate(self.model, self.env_id, self.seed, self.episodes)))
        self.eval_seconds += time.perf_counter() - start

    def _on_step(self) -> bool:
        return True

    def on_update_end(self):
        if self.num_timesteps >= self.next_eval:
            start = time.perf_counter()
            ret = evaluate(self.model, self.env_id, self.seed, self.episodes)
            self.curve.append((int(self.num_timesteps), ret))
            self.eval_seconds += time.perf_counter() - start
            while self.next_eval <= self.num_timesteps:
                self.next_eval += self.interval


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--interval", type=int, default=5_000)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    hp = dict(ZOO[args.env])
    env = make_vec_env(args.env, n_envs=hp.pop("n_envs"), seed=args.seed)
    model = TRPO("MlpPolicy", env, seed=args.seed, verbose=0, **hp)
    callback = ProtocolEval(args.env, args.seed + 10_000, args.interval, args.episodes)
    # sb3 has no post-update hook: evaluate after each learn() chunk of one rollout
    rollout = model.n_steps * model.n_envs
    start = time.perf_counter()
    model.learn(total_timesteps=rollout, callback=callback, reset_num_timesteps=True)
    callback.on_update_end()
    while model.num_timesteps < args.frames:
        model.learn(total_timesteps=rollout, callback=callback, reset_num_timesteps=False)
        callback.on_update_end()
    wall = time.perf_counter() - start - callback.eval_seconds
    with open(args.out, "w") as f:
        json.dump({"library": "sb3-contrib", "algorithm": "TRPO (rl-zoo)", "env": args.env,
                   "seed": args.seed, "frames": int(model.num_timesteps), "wall_s": wall,
                   "fps": model.num_timesteps / wall, "eval_curve": callback.curve},
                  f, indent=1)


if __name__ == "__main__":
    main()
