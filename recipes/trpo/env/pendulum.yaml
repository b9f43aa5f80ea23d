# @package _global_
# TRPO on Pendulum-v1 with a diagonal Gaussian policy (state-independent log-std).
# Same fields as config.yaml; only the differences are listed here.
env:
  id: Pendulum-v1
  num_envs: 8

collector:
  frames_per_batch: 2048
  total_frames: 200000

loss:
  gamma: 0.95
  gae_lambda: 0.95

optim:
  max_kl: 0.02
  critic_lr: 0.003
  critic_epochs: 20

eval:
  interval_frames: 10000
  max_steps: 200              # Pendulum episodes are 200 steps
