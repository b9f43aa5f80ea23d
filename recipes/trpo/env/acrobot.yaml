# @package _global_
# TRPO on Acrobot-v1 for throughput: 64 copies stepped together, 2,048 frames per
# iteration (32 steps per copy), the critic in 5 passes of 256-row minibatches at 3e-3.
# Tuned on seeds 0-4 (100k frames, two runs at a time): every seed stable at -100, from a
# median 65,536 frames (8 copies, config.yaml's base settings, now preset=sample_efficient:
# 70,656, 4 of 5 seeds, in the 2026-12-13 suite). Only the differences from config.yaml.
env:
  id: Acrobot-v1
  num_envs: 64
  stagger_starts: true         # early on every episode runs to the 500-step limit, so the
                               # copies would stay in phase: seeds 0-4 with it, stable at
                               # -100 on 5 of 5 from a median 55,296 frames (2026-12-18,
                               # benchmarks/results/trpo_stagger_tuning; 65,536 without)

collector:
  frames_per_batch: 2048

optim:
  critic_lr: 0.003
  critic_epochs: 5
  critic_minibatch: 256
