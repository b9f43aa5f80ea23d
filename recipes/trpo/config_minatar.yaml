# The same as env=minatar_breakout: recipes/trpo/env/minatar_breakout.yaml holds the settings.
defaults:
  - config
  - override env: minatar_breakout
  - _self_
