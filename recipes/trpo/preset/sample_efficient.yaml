# @package _global_
# Sample efficiency over throughput: CartPole-v1's default until 2026-12-17, config.yaml's
# base settings, 8 copies and 1,024 frames per iteration (128 steps per copy), the critic
# in 10 passes of 128-row minibatches at 1e-3. On another env group it replaces that
# group's copies, batch and critic with these (tuned for CartPole). On CartPole-v1 (seed 0) the evaluation return reaches 500 by
# 15,360 frames and stays there, at about a third of the default's frames/s:
#   python recipes/trpo/train.py preset=sample_efficient
env:
  num_envs: 8

collector:
  frames_per_batch: 1024

optim:
  critic_lr: 0.001
  critic_epochs: 10
  critic_minibatch: 128
