# @package _global_
# TRPO on CartPole-v1, the default run, tuned for throughput: 128 copies stepped together,
# 4,096 frames per iteration (32 steps per copy), the critic in 6 passes of 256-row
# minibatches at 3e-3. Held-out seeds 5-9 (2026-12-17, benchmarks/results/suite_heldout_trpo):
# every seed stable at 475 from a median 53,248 frames, at 1.69x Tianshou's and 4.55x
# sb3-contrib's frames/s. preset=sample_efficient (config.yaml's base settings: 8 copies,
# 1,024 frames, critic 10 x 128 at 1e-3) reaches 500 in about a third of the frames at
# about a third of the frames/s (docs/trpo.md, "Throughput"). Only the differences from
# config.yaml.
env:
  id: CartPole-v1
  num_envs: 128

collector:
  frames_per_batch: 4096

optim:
  critic_lr: 0.003
  critic_epochs: 6
  critic_minibatch: 256
