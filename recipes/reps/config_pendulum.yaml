# REPS on Pendulum-v1 with a Gaussian policy (state-independent log-std):
#   python recipes/reps/train.py --config-name config_pendulum
# δ is the GAE advantage of a regression critic (loss.form=advantage): with the dual's own
# V (bellman or returns form) REPS did not swing the pendulum up (docs/reps.md).
# The same as env=pendulum: recipes/reps/env/pendulum.yaml holds the settings.
defaults:
  - config
  - override env: pendulum
  - _self_
