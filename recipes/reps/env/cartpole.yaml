# @package _global_
# REPS on CartPole-v1, the default (2026-12-18): δ is the GAE advantage of a regression
# critic (loss.form=advantage, V-MPO's E-step; the dual in η_P alone), with Acrobot's
# envs, critic and 3-step policy fit (env/acrobot.yaml). Tuning seeds 0-4: stable at 475
# from a median 30,720 frames at 13,670 frames/s (benchmarks/results/reps_cartpole_advantage/).
# The report's form, the dual's own V over random Fourier features with γ = 1, is
# env=cartpole_bellman (config.yaml's base values): stable from a median 40,960 frames,
# at about a sixth of the frames/s (docs/reps.md).
env:
  id: CartPole-v1
  num_envs: 32
  stagger_starts: true         # as on Acrobot (the settings were taken whole from there)
  reward_scale: 0.1            # the critic's targets ÷ 10; the weights exp(Â/η_P) do not
                               # change with Â's scale (η_P is solved for the KL bound)

collector:
  frames_per_batch: 2048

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
  fit_steps: 3                 # a short fit is the step size (docs/reps.md, Acrobot)
