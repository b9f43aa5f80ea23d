# @package _global_
# REPS on Acrobot-v1: python recipes/reps/train.py --config-name config_acrobot
# δ is the GAE advantage of a regression critic (loss.form=advantage, as config_pendulum),
# and the weighted policy fit takes 3 Adam steps: with the dual's own V (bellman form)
# every seed stayed at −500, and with 20 or more fit steps most seeds did (docs/reps.md,
# benchmarks/results/reps_acrobot_tuning/).
env:
  id: Acrobot-v1
  num_envs: 8

collector:
  frames_per_batch: 2048       # 49 iterations in 100k frames; 4,096 gave half as many

loss:
  form: advantage
  discount: 0.99
  gae_lambda: 0.95

value:
  kind: mlp

optim:
  fit_steps: 3                 # a short fit is the step size: 20 steps collapsed the policy
                               # before it found the goal on most seeds

