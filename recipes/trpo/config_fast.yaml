# TRPO on CartPole-v1 for throughput: 128 copies stepped together, 4,096 frames per
# iteration (32 steps per copy), a shorter, faster critic fit. 3.4× the frames/s of
# config.yaml paired per seed (seeds 0-4, 2026-12-13 suite, benchmarks/results/suite),
# for about 2.7× the frames to a stable 475 (docs/trpo.md, "Throughput"):
#   python recipes/trpo/train.py --config-name config_fast
# Long-episode envs (Acrobot-v1: 500 steps) need config.yaml's longer per-copy segments.
# The same as preset=fast: recipes/trpo/preset/fast.yaml holds the settings.
defaults:
  - config
  - override preset: fast
  - _self_
