# @package _global_
# MDPO on CartPole-v1, tuned on seeds 0-4 (2026-12-18,
# benchmarks/results/mdpo_env_settings_tuning/cart_64): 64 copies × 32 steps per batch,
# the policy's Adam at 0.003, the critic as TRPO's CartPole critic (6 passes of 256 rows).
# 5 of 5 stable at 475 from a median 40,960 frames, at 11,937 frames/s; config.yaml's
# base values (32 copies, lr 0.001, 10 passes of 512) were stable on 4 of 5 held-out seeds.
env:
  num_envs: 64

optim:
  lr: 0.003
  critic_lr: 0.003
  critic_epochs: 6
  critic_minibatch: 256
