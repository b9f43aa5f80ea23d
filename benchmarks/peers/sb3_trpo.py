"""sb3-contrib TRPO with rl-zoo's settings (hyperparams/trpo.yml), under the protocol.

    python benchmarks/peers/sb3_trpo.py --env CartPole-v1 --seed 0 --frames 100000 --out run.json

Needs the ``bench`` extra (sb3-contrib). torchrl_mirror never imports this file.
"""

from __future__ import annotations

from common import parse_args
from sb3_common import run
from sb3_contrib import TRPO

# rl-zoo hyperparams/trpo.yml; every other setting is sb3-contrib's default (CG 15 steps,
# damping 0.1 unless set, line search ×0.8 up to 10 times, target_kl 0.01)
ZOO = {
    "CartPole-v1": dict(n_envs=2, n_timesteps=1e5, n_steps=512, batch_size=512,
                        cg_damping=1e-3, gae_lambda=0.98, gamma=0.99, learning_rate=1e-3,
                        n_critic_updates=20),
    "Acrobot-v1": dict(normalize=True, n_envs=2, n_timesteps=1e5, n_steps=1024),
    "Pendulum-v1": dict(n_envs=2, n_timesteps=1e5, n_steps=1024, gamma=0.9,
                        n_critic_updates=15, use_sde=True, sde_sample_freq=4),
}

if __name__ == "__main__":
    run(TRPO, ZOO, parse_args(__doc__.splitlines()[0]), library="sb3-contrib",
        algorithm="TRPO (rl-zoo)")
