# @package _global_
# A3C on Acrobot-v1: config.yaml's 16 envs per worker and reward scale 0.1, with the
# rate 7e-4 (the recipe's before 2026-12-18). Tuned on seeds 0-4, 100k frames: stable
# at -100 on 5 of 5 from a median 6,160 frames; without the reward scale 0 of 5
# (benchmarks/results/a3c_reward_scale_tuning/table.md).
#   python recipes/a3c/train.py env=acrobot
env:
  id: Acrobot-v1

optim:
  lr: 0.0007
  critic_lr: 0.0007
