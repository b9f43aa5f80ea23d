"""stable-baselines3 A2C with rl-zoo's settings (hyperparams/a2c.yml), under the protocol.

    python benchmarks/peers/sb3_a2c.py --env CartPole-v1 --seed 0 --frames 100000 --out run.json

Needs the ``bench`` extra (stable-baselines3). torchrl_mirror never imports this file.
"""

from __future__ import annotations

from common import parse_args
from sb3_common import run
from stable_baselines3 import A2C

# rl-zoo hyperparams/a2c.yml; every other setting is sb3's default (n_steps 5, RMSprop,
# lr 7e-4, gae_lambda 1, vf_coef 0.5, max_grad_norm 0.5). "lin_7e-4" decays over the zoo's
# n_timesteps, so a shorter budget sees only the start of the schedule.
ZOO = {
    "CartPole-v1": dict(n_envs=8, n_timesteps=5e5, ent_coef=0.0),
    "Acrobot-v1": dict(normalize=True, n_envs=16, n_timesteps=5e5, ent_coef=0.0),
    "Pendulum-v1": dict(normalize=True, n_envs=8, n_timesteps=1e6, ent_coef=0.0,
                        max_grad_norm=0.5, n_steps=8, gae_lambda=0.9, vf_coef=0.4, gamma=0.9,
                        use_rms_prop=True, normalize_advantage=False,
                        learning_rate="lin_7e-4", use_sde=True,
                        policy_kwargs=dict(log_std_init=-2, ortho_init=False)),
}

if __name__ == "__main__":
    run(A2C, ZOO, parse_args(__doc__.splitlines()[0]), library="stable-baselines3",
        algorithm="A2C (rl-zoo)")
