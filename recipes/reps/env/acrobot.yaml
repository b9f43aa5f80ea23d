# @package _global_
# REPS on Acrobot-v1: python recipes/reps/train.py --config-name config_acrobot
# δ is the GAE advantage of a regression critic (loss.form=advantage, as config_pendulum),
# and the weighted policy fit takes 3 Adam steps: with the dual's own V (bellman form)
# every seed stayed at −500, and with 20 or more fit steps most seeds did (docs/reps.md,
# benchmarks/results/reps_acrobot_tuning/).
# The envs and the critic are TRPO's Acrobot ones (2026-12-18,
# benchmarks/results/reps_acrobot_env_settings/): 32 staggered copies, the learner's
# rewards × 0.1, 5 critic passes of 256 rows at 3e-3. Stable at -100 on 4 of seeds 0-4 and 5
# of seeds 10-14 (8 copies before: 4 and 5), at about 3× the frames/s.
env:
  id: Acrobot-v1
  num_envs: 32
  stagger_starts: true         # early on every episode runs to the 500-step limit, so the
                               # copies would reset in phase (envs/staggered_start.py)
  reward_scale: 0.1            # the critic's targets ÷ 10; the weights exp(Â/η_P) do not
                               # change with the scale (η_P is solved for the KL bound)

collector:
  frames_per_batch: 2048       # 49 iterations in 100k frames; 4,096 gave half as many

loss:
  form: advantage
  discount: 0.99
  gae_lambda: 0.95

value:
  kind: mlp
  critic_lr: 0.003
  critic_epochs: 5
  critic_minibatch: 256

optim:
  fit_steps: 3                 # a short fit is the step size: 20 steps collapsed the policy
                               # before it found the goal on most seeds
