# TRPO on Acrobot-v1: python recipes/trpo/train.py --config-name config_acrobot
# The same as env=acrobot: recipes/trpo/env/acrobot.yaml holds the settings.
defaults:
  - config
  - override env: acrobot
  - _self_
