seed: 0
device: auto
threads: 1
env:
  id: MinAtar/Breakout-v1
  num_envs: 32
  normalize: none
collector:
  frames_per_batch: 4096
  total_frames: 1000000
model:
  policy: auto
  hidden:
  - 256
  - 256
  activation: tanh
  critic_hidden:
  - 256
  - 256
loss:
  gamma: 0.99
  gae_lambda: 0.95
  kl_direction: reverse
  normalize_advantage: true
step_size:
  schedule: linear
  initial: 1.0
optim:
  lr: 0.001
  epochs: 4
  minibatch: 1024
  critic_lr: 0.001
  critic_epochs: 4
  critic_minibatch: 1024
eval:
  interval_frames: 50000
  episodes: 10
  max_steps: 10000
  policy: mode
logger:
  backend: none
  project: torchrl_mirror
  offline: true
checkpoint:
  interval: 0
  resume: null
