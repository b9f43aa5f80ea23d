# TRPO on CartPole-v1 for throughput: 128 copies stepped together, 4,096 frames per
# iteration (32 steps per copy), a shorter, faster critic fit. Since 2026-12-17 these are
# the default CartPole settings (recipes/trpo/env/cartpole.yaml), so this name runs the
# same as config.yaml; kept so that older commands and result files still run:
#   python recipes/trpo/train.py --config-name config_fast
# preset=fast applies the same settings to any env.
defaults:
  - config
  - override preset: fast
  - _self_
