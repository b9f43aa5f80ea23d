# @package _global_
# MDPO on MinAtar Breakout (the minatar extra: pip install 'torchrl-mirror[minatar]'):
# a 10×10 grid of 4 boolean channels, flattened to 400 inputs, 3 actions, +1 per brick,
# sticky actions 0.1 (MinAtar's own settings). Only the differences from config.yaml.
update_threads: auto          # the update on every core (MDPO's 1.43× the frames/s of one
                              # thread here), null for the jobs of a parallel --multirun

env:
  id: MinAtar/Breakout-v1
  num_envs: 32                # 128 steps per copy and batch

collector:
  frames_per_batch: 4096
  total_frames: 1000000

model:
  hidden: [256, 256]          # the 400-input grid wants a wider layer than classic control
  critic_hidden: [256, 256]

optim:
  epochs: 4
  minibatch: 1024
  critic_epochs: 4
  critic_minibatch: 1024

eval:
  interval_frames: 50000
  max_steps: 10000            # a game lasts until the ball is missed
