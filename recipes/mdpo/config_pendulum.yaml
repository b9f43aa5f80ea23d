# The same as env=pendulum: recipes/mdpo/env/pendulum.yaml holds the settings.
defaults:
  - config
  - override env: pendulum
  - _self_
