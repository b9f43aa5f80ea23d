# The report's setup (§4.2.3): ALE/Breakout-v5 grayscale frames (rendered so by ALE),
# resized to 64×64 and flattened to a 4096-vector; policy: one 64-unit layer and a softmax
# over the actions (262,468 parameters on Breakout). Space Invaders:
# env.id=ALE/SpaceInvaders-v5.
# The same as env=breakout_native: the native backend (ale-py's C++ AtariVectorEnv, the
# copies in two groups stepped in turn, the update on every core), the default since its
# 2M-frame runs matched the gymnasium backend's (docs/trpo.md, item 11). env=breakout is
# the gymnasium backend: an exact resume (the emulators are saved) and sampling=vine need
# it, and every Breakout and Space Invaders run published before 2026-12-22 used it.
defaults:
  - config
  - override env: breakout_native
  - _self_
