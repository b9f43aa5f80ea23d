# REPS on the report's Atari setup: python recipes/reps/train.py --config-name config_atari
# Breakout-v5 (frame skip 4, sticky actions 0.25), 64×64 grayscale frames flattened to
# 4096 values, the report's policy (one 64-unit layer). A value function of 4096 inputs
# fitted by the dual on each batch of samples would fit it exactly, so δ is the GAE
# advantage of a regression critic (loss.form=advantage, V-MPO's E-step), as on Pendulum.
# Not tuned: the report runs TRPO on Atari, not REPS; this config is there to compare.
# The same as env=breakout: recipes/reps/env/breakout.yaml holds the settings.
defaults:
  - config
  - override env: breakout
  - _self_
