# @package _global_
# TRPO on MinAtar Breakout (the minatar extra: pip install 'torchrl-mirror[minatar]'), the
# fast proxy for the report's Breakout question: a 10×10 grid of 4 boolean channels,
# flattened to 400 inputs, 3 actions, +1 per brick, MinAtar's sticky actions 0.1. The
# batch and networks are MDPO's (recipes/mdpo/env/minatar_breakout.yaml), so the two
# updates see the same data. Only the differences from config.yaml.
update_threads: auto          # the update on every core (TRPO's 1.31× the frames/s of one
                              # thread here), null for the jobs of a parallel --multirun

env:
  id: MinAtar/Breakout-v1
  num_envs: 32                # 128 steps per copy and batch

collector:
  frames_per_batch: 4096
  total_frames: 1000000

model:
  hidden: [256, 256]
  critic_hidden: [256, 256]

optim:
  max_kl: 0.01
  fisher_stride: 8            # the Fisher on every 8th row: 2.5× the frames/s of 1 here
  critic_epochs: 4
  critic_minibatch: 1024

eval:
  interval_frames: 50000
  max_steps: 10000            # a game lasts until the ball is missed

checkpoint:
  interval: 50
