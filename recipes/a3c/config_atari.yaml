# A3C on Breakout with the report's setup (§4.2.3): 64×64 grayscale frames, flattened (ALE
# grayscale → LinearResize: ToTensorImage → Resize(64, 64) as two matmuls;
# env.grayscale=transform for RGB →
# ToTensorImage → GrayScale → Resize), and one 64-unit hidden layer with a softmax.
#   python recipes/a3c/train.py --config-name config_atari
#   python recipes/a3c/train.py --config-name config_atari env.id=ALE/SpaceInvaders-v5
# The same as env=breakout: recipes/a3c/env/breakout.yaml holds the settings.
defaults:
  - config
  - override env: breakout
  - _self_
