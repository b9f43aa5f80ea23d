# @package _global_
# TRPO on Acrobot-v1: 32 copies stepped together, 2,048 frames per iteration (64 steps
# per copy), staggered first episodes, the critic in 5 passes of 256-row minibatches at
# 3e-3. Tuned on seeds 0-4 and 10-14 (100k frames; never the held-out 5-9):
# benchmarks/results/trpo_acrobot_envs_tuning/table.md. 32 copies: stable at -100 on 10 of
# 10 from a median 50,176 frames; 64 copies (the setting before 2026-12-18): 9 of 10 from
# 68,608, at 1.2x the frames/s. Rewards x 0.1 since 2026-12-21 (below). Only the
# differences from config.yaml.
env:
  id: Acrobot-v1
  num_envs: 32
  reward_scale: 0.1            # the learner's rewards (training envs only; evaluation and
                               # logged returns stay the env's own): the critic's targets
                               # of order -10, not -100. Seeds 0-4 and 10-24, the disjoint
                               # evaluation seeding: stable at -100 on 19 of 20 from a
                               # median 28,672 frames; without, 18 of 20, two seeds stuck
                               # at -500 (benchmarks/results/trpo_acrobot_protocol_tuning)
  stagger_starts: true         # early on every episode runs to the 500-step limit, so the
                               # copies would stay in phase (benchmarks/results/
                               # trpo_stagger_tuning: 5 of 5 with it, seeds 0-4)

collector:
  frames_per_batch: 2048

optim:
  critic_lr: 0.003
  critic_epochs: 5
  critic_minibatch: 256
