# TRPO on Pendulum-v1 with a diagonal Gaussian policy (state-independent log-std).
# Same fields as config.yaml; only the differences are listed here.
# The same as env=pendulum: recipes/trpo/env/pendulum.yaml holds the settings.
defaults:
  - config
  - override env: pendulum
  - _self_
