# The same as env=acrobot: recipes/mdpo/env/acrobot.yaml holds the settings.
defaults:
  - config
  - override env: acrobot
  - _self_
