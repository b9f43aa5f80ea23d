# @package _global_
# REPS on CartPole-v1 in the report's form: config.yaml's own settings (loss.form=bellman,
# γ = 1, V over 128 random Fourier features in the dual, 4,096-frame batches, a 200-step
# policy fit). python recipes/reps/train.py env=cartpole_bellman
env:
  id: CartPole-v1
