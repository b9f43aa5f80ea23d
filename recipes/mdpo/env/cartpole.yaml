# @package _global_
# MDPO on CartPole-v1. 32 copies × 32 steps per batch (2026-12-21, tuning seeds 5-24,
# benchmarks/results/mdpo_cartpole_updates_tuning: 20 of 20 stable at 475 from a median
# 33,280 frames; the 64 × 32 batches before: 20 of 20 from 45,056 at about 1.3× the
# frames/s; 16 × 32: 19 of 20 from 25,088 at about half the frames/s), two policy steps of
# 512 rows per pass; the policy's Adam at 0.003, the critic as TRPO's CartPole critic (6
# passes of 256 rows). Tuned first on seeds 0-4 (2026-12-18, mdpo_env_settings_tuning).
env:
  num_envs: 32

collector:
  frames_per_batch: 1024

optim:
  lr: 0.003
  minibatch: 512
  critic_lr: 0.003
  critic_epochs: 6
  critic_minibatch: 256
