# REPS on Acrobot-v1 with the advantage form and a 3-step policy fit:
#   python recipes/reps/train.py --config-name config_acrobot
# The same as env=acrobot: recipes/reps/env/acrobot.yaml holds the settings.
defaults:
  - config
  - override env: acrobot
  - _self_
