# @package _global_
# MDPO on Acrobot-v1, tuned on seeds 0-4 (2026-12-18,
# benchmarks/results/mdpo_env_settings_tuning/acro2): TRPO's Acrobot envs (32 staggered
# copies), the learner's rewards × 0.1 (TorchRL's RewardScaling on the training envs; the
# evaluation reports the env's own return), longer GAE traces, and 20 policy and 20
# critic steps per batch. 5 of 5 stable at -100 from a median 30,720 frames, 9,785 frames/s.
# Before (8 copies, unscaled rewards, 160 critic steps a batch): 4 of 5 from 81,920, 2,318
# frames/s. 64 copies ran at 12,881 frames/s but dipped below -100 late (median 96,256:
# acro3 in the same folder).
env:
  id: Acrobot-v1
  num_envs: 32
  stagger_starts: true         # early on every episode runs to the 500-step limit, so the
                               # copies would reset in phase (envs/staggered_start.py)
  reward_scale: 0.1            # the critic's targets ÷ 10 (benchmarks/results/mdpo_reward_scale)

loss:
  gae_lambda: 0.98

step_size:
  initial: 3.0                 # t_0 (2026-12-21, tuning seeds 5-24, forward KL: 20 of 20
                               # stable from a median 40,960 frames; t_0 = 1: 20 of 20 from
                               # 55,296; benchmarks/results/mdpo_lr_schedule_tuning)

optim:
  minibatch: 1024              # 2 policy steps per pass, 20 per batch
  critic_lr: 0.003
  critic_epochs: 5
  critic_minibatch: 512        # 4 critic steps per pass, 20 per batch
