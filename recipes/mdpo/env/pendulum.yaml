# @package _global_
# MDPO on Pendulum-v1 with a diagonal Gaussian policy (state-independent log-std), tuned
# on seeds 0-4 (2026-12-18, benchmarks/results/mdpo_env_settings_tuning/pend_lr3): TRPO's
# Pendulum envs and critic (128 staggered copies × 16 steps per batch, γ = 0.95, 20 passes
# of 512 rows at 0.01) and the policy's Adam at 0.003. 5 of 5 stable at -200 from a median
# 86,016 frames (final -128 to -150), 9,404 frames/s. Before (8 copies, γ = 0.9, 320 critic
# steps a batch): stable only at the last evaluation on 4 of 5 seeds, 2,685 frames/s.
env:
  id: Pendulum-v1
  num_envs: 128
  stagger_starts: true        # Pendulum's episodes all last 200 steps: copies that reset
                              # together stay in phase (envs/staggered_start.py)

loss:
  gamma: 0.95
  gae_lambda: 0.95

optim:
  lr: 0.003
  critic_lr: 0.01
  critic_epochs: 20
  critic_minibatch: 512
  lr_schedule: linear          # both Adam rates to 0 over the run (2026-12-21, tuning seeds
                               # 5-24, forward KL: 19 of 20 stable, against 15 of 20 with
                               # constant rates; benchmarks/results/mdpo_lr_schedule_tuning)

eval:
  interval_frames: 5000
  max_steps: 200              # Pendulum episodes are 200 steps
