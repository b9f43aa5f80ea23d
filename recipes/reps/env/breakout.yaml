# @package _global_
# REPS on the report's Atari setup: python recipes/reps/train.py --config-name config_atari
# Breakout-v5 (frame skip 4, sticky actions 0.25), 64×64 grayscale frames flattened to
# 4096 values, the report's policy (one 64-unit layer). A value function of 4096 inputs
# fitted by the dual on each batch of samples would fit it exactly, so δ is the GAE
# advantage of a regression critic (loss.form=advantage, V-MPO's E-step), as on Pendulum.
# Not tuned: the report runs TRPO on Atari, not REPS; this config is there to compare.
env:
  id: ALE/Breakout-v5
  num_envs: 8

collector:
  frames_per_batch: 4096       # agent steps (each is 4 emulator frames)
  total_frames: 2000000

model:
  hidden: [64]                 # the report's single 64-unit layer
  activation: tanh             # the report does not say; tanh is our choice

value:
  kind: mlp
  hidden: [64]
  critic_epochs: 3
  critic_minibatch: 512

loss:
  form: advantage
  discount: 0.99
  gae_lambda: 0.95

eval:
  interval_frames: 100000
  episodes: 4
  max_steps: 10000
  policy: sample               # the sampled policy: Breakout waits for FIRE after each lost life

checkpoint:
  interval: 20
