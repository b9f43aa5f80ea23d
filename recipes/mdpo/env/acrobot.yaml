# @package _global_
# MDPO on Acrobot-v1. Its episodes last up to 500 steps and reward only at the goal, so
# each of 8 copies runs 256 steps per batch (config.yaml: 32 copies × 64 steps).
env:
  id: Acrobot-v1
  num_envs: 8
