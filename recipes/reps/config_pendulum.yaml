# REPS on Pendulum-v1 with a Gaussian policy (state-independent log-std):
#   python recipes/reps/train.py --config-name config_pendulum
defaults:
  - config
  - _self_

env:
  id: Pendulum-v1
  num_envs: 8

collector:
  frames_per_batch: 4096
  total_frames: 500000

model:
  initial_log_std: 0.0

loss:                         # the episodic form learned here; the Bellman form did not
  form: returns               # (see docs/reps.md)
  discount: 0.95

value:
  kind: fourier
  fourier_features: 256
  length_scale: 2.0

eval:
  interval_frames: 5000
  max_steps: 200              # Pendulum episodes are 200 steps
