"""Running a stable-baselines3 algorithm under the protocol (sb3_trpo.py, sb3_a2c.py,
sb3_ppo.py).

One ``learn()`` call, so learning-rate schedules see the whole run. The callback evaluates
at ``on_rollout_start``: sb3 calls it after the previous ``train()``, i.e. at an update
boundary. rl-zoo's ``normalize: true`` becomes a ``VecNormalize`` whose observation
statistics the evaluation reads (frozen) while the returns it reports stay raw.
"""

from __future__ import annotations

import torch
from common import ProtocolClock, package_versions, write_result
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize


class _EvalAtUpdateBoundary(BaseCallback):
    def __init__(self, clock: ProtocolClock):
        super().__init__()
        self.clock = clock

    def _on_rollout_start(self) -> None:
        self.clock.maybe_evaluate(self.model.num_timesteps)

    def _on_step(self) -> bool:
        return True


def linear(initial: float, zoo_timesteps: float, budget: int):
    """rl-zoo's ``lin_<x>``: x · (1 − t / zoo_timesteps), as in a full zoo run cut at the
    budget (sb3 passes progress_remaining = 1 − t / budget)."""
    return lambda remaining: initial * (1.0 - (1.0 - remaining) * budget / zoo_timesteps)


def run(algorithm_cls, zoo: dict, args, *, library: str, algorithm: str) -> None:
    torch.set_num_threads(1)
    hp = dict(zoo[args.env])
    n_envs, normalize = hp.pop("n_envs"), hp.pop("normalize", False)
    zoo_timesteps = hp.pop("n_timesteps")
    for key in ("learning_rate", "clip_range"):  # rl-zoo's "lin_7e-4"
        if isinstance(hp.get(key), str):
            hp[key] = linear(float(hp[key][4:]), zoo_timesteps, args.frames)
    env = make_vec_env(args.env, n_envs=n_envs, seed=args.seed)
    if normalize:
        env = VecNormalize(env, gamma=hp.get("gamma", 0.99))
    model = algorithm_cls("MlpPolicy", env, seed=args.seed, verbose=0, **hp)

    def act(obs):
        if normalize:
            obs = env.normalize_obs(obs)
        return model.predict(obs, deterministic=True)[0]

    clock = ProtocolClock(act, args.env, args.seed, args.interval, args.episodes)
    model.learn(total_timesteps=args.frames, callback=_EvalAtUpdateBoundary(clock))
    wall = clock.finish(model.num_timesteps)
    settings = dict(zoo[args.env])
    write_result(args.out, library=library, algorithm=algorithm, env=args.env, seed=args.seed,
                 frames=model.num_timesteps, wall_s=wall, curve=clock.curve, settings=settings,
                 versions=package_versions("stable_baselines3", "sb3_contrib", "torch",
                                           "gymnasium"))
