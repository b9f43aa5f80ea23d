# @package _global_
# TRPO on Pendulum-v1 with a diagonal Gaussian policy (state-independent log-std).
# Same fields as config.yaml; only the differences are listed here.
env:
  id: Pendulum-v1
  num_envs: 128               # 16 steps per copy and batch; tuned on seeds 0-4, 100k frames
                              # (2026-12-18, benchmarks/results/trpo_stagger_tuning): 5 of 5
                              # stable at -200 from a median 61,440 frames, 1.08x the
                              # frames/s of 64 staggered copies (4 of 5). Without
                              # stagger_starts 32 copies were stable on none of seeds 0-2
                              # (benchmarks/results/pendulum_stagger_tuning)
  stagger_starts: true        # Pendulum's episodes all last 200 steps: copies that reset
                              # together stay in phase, and a batch of 32 steps per copy
                              # would hold one slice of the episode (envs/staggered_start.py)

collector:
  frames_per_batch: 2048
  total_frames: 200000

loss:
  gamma: 0.95
  gae_lambda: 0.95

optim:
  max_kl: 0.02                # δ at the first frame, annealed linearly to 0.005 at the last:
  max_kl_schedule: linear     # 20 of 20 tuning seeds (0-4, 10-24) stable at -200 within
  max_kl_final: 0.005         # 100k frames from a median 61,440 (fixed δ 0.02: 19 of 20,
                              # 68,608), final policies -153.5 median over 500 episodes
                              # (-155.9); benchmarks/results/trpo_pendulum_final_policy
  critic_lr: 0.01             # 20 passes in minibatches of 512 (80 Adam steps a batch):
  critic_epochs: 20           # the 128-row minibatches' curves on seeds 0-4 (median
  critic_minibatch: 512       # stable -200 from 61,440 at 100k frames, 5 of 5) at 1.5-1.6x
                              # the frames/s (seed 0 alone, twice each, 2026-12-17)

eval:
  interval_frames: 10000
  max_steps: 200              # Pendulum episodes are 200 steps
