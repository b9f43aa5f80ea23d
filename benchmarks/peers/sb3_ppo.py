"""stable-baselines3 PPO with rl-zoo's settings (hyperparams/ppo.yml), under the protocol.

    python benchmarks/peers/sb3_ppo.py --env CartPole-v1 --seed 0 --frames 100000 --out run.json

Needs the ``bench`` extra (stable-baselines3). torchrl_mirror never imports this file.
"""

from __future__ import annotations

from common import parse_args
from sb3_common import run
from stable_baselines3 import PPO

# rl-zoo hyperparams/ppo.yml (CartPole-v1 and Pendulum-v1 marked "Tuned" there); every
# other setting is sb3's default (n_steps 2048, batch_size 64, n_epochs 10, lr 3e-4,
# clip_range 0.2, gae_lambda 0.95, max_grad_norm 0.5). "lin_x" decays over the zoo's
# n_timesteps, so a shorter budget sees only the start of the schedule.
ZOO = {
    "CartPole-v1": dict(n_envs=8, n_timesteps=1e5, n_steps=32, batch_size=256,
                        gae_lambda=0.8, gamma=0.98, n_epochs=20, ent_coef=0.0,
                        learning_rate="lin_0.001", clip_range="lin_0.2"),
    "Acrobot-v1": dict(normalize=True, n_envs=16, n_timesteps=1e6, n_steps=256,
                       gae_lambda=0.94, gamma=0.99, n_epochs=4, ent_coef=0.0),
    "Pendulum-v1": dict(n_envs=4, n_timesteps=1e5, n_steps=1024, gae_lambda=0.95, gamma=0.9,
                        n_epochs=10, ent_coef=0.0, learning_rate=1e-3, clip_range=0.2,
                        use_sde=True, sde_sample_freq=4),
}

if __name__ == "__main__":
    run(PPO, ZOO, parse_args(__doc__.splitlines()[0]), library="stable-baselines3",
        algorithm="PPO (rl-zoo)")
