# The report's setup (§4.2.3): ALE/Breakout-v5 grayscale frames (rendered so by ALE) →
# LinearResize (ToTensorImage → Resize(64, 64) → flatten, as two matmuls) → a 4096-vector
# (env.grayscale=transform: RGB → ToTensorImage → TorchRL's GrayScale → Resize → flatten);
# policy: one 64-unit layer and a softmax over the actions (262,468 parameters on
# Breakout). Space Invaders: env.id=ALE/SpaceInvaders-v5.
# The same as env=breakout: recipes/trpo/env/breakout.yaml holds the settings.
defaults:
  - config
  - override env: breakout
  - _self_
