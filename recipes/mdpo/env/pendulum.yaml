# @package _global_
# MDPO on Pendulum-v1 with a diagonal Gaussian policy (state-independent log-std), tuned
# on seeds 0-3 (docs/mdpo.md). Only the differences from config.yaml.
env:
  id: Pendulum-v1
  num_envs: 8                 # 256 steps per copy and batch (episodes are 200 steps)

loss:
  gamma: 0.9                  # Pendulum's reward is immediate: a short horizon
  gae_lambda: 0.95

optim:
  critic_lr: 0.003
  critic_epochs: 20           # 20 passes of 128-row minibatches: 320 critic steps per batch
  critic_minibatch: 128

eval:
  interval_frames: 5000
  max_steps: 200              # Pendulum episodes are 200 steps
