# TRPO on CartPole-v1 with 8 copies, for sample efficiency (the default before
# 2026-12-17): python recipes/trpo/train.py --config-name config_sample_efficient
# The same as preset=sample_efficient: recipes/trpo/preset/sample_efficient.yaml holds the
# settings.
defaults:
  - config
  - override preset: sample_efficient
  - _self_
