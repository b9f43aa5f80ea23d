# @package _global_
# REPS on Pendulum-v1 with a Gaussian policy (state-independent log-std):
#   python recipes/reps/train.py --config-name config_pendulum
# δ is the GAE advantage of a regression critic (loss.form=advantage): with the dual's own
# V (bellman or returns form) REPS did not swing the pendulum up (docs/reps.md).
env:
  id: Pendulum-v1
  num_envs: 8

collector:
  frames_per_batch: 4096
  total_frames: 500000

model:
  initial_log_std: 0.0

loss:
  form: advantage
  discount: 0.99
  gae_lambda: 0.95

value:
  kind: mlp

optim:
  fit_steps: 20               # a short fit: 200 steps over-fit the heavy samples' actions and
                              # collapsed the std before the swing-up on some seeds

eval:
  interval_frames: 5000
  max_steps: 200              # Pendulum episodes are 200 steps
