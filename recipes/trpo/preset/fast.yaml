# @package _global_
# Throughput on any env: the default CartPole-v1 settings (recipes/trpo/env/cartpole.yaml),
# 128 copies stepped together, 4,096 frames per iteration (32 steps per copy), a shorter,
# faster critic fit. On CartPole-v1, 3.4x the frames/s of preset=sample_efficient paired
# per seed (seeds 0-4, 2026-12-13 suite, benchmarks/results/suite), for about 2.7x the
# frames to a stable 475 (docs/trpo.md, "Throughput"). On Acrobot-v1 these settings fail
# on some seeds; config_acrobot (32 copies, critic 5 x 256) is tuned for it.
env:
  num_envs: 128

collector:
  frames_per_batch: 4096

optim:
  critic_lr: 0.003
  critic_epochs: 6
  critic_minibatch: 256
