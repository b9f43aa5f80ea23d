# @package _global_
# A3C on a known finite MDP, evaluated exactly (ρ(π)), with tabular actor and critic:
# where the two variants differ. A3C keeps β fixed (and its iteration has no known
# limit); Neu et al.'s dual averaging lets the regularization 1/η_k vanish.
#   python recipes/a3c/train.py --config-name config_garnet variant=a3c
#   python recipes/a3c/train.py --config-name config_garnet variant=dual_averaging
env:
  id: finite/Garnet-10-4-2-s0
  num_envs: 4
  # config.yaml's 16 envs per worker, reward scale 0.1 and learning rate 2e-3 are tuned
  # for CartPole; this env keeps the settings it was run with before 2026-12-18
  reward_scale: 1.0

collector:
  total_frames: 200000

model:
  hidden: []                  # tabular softmax policy
  critic_hidden: []           # tabular V

loss:
  gamma: 0.99

eval:
  interval_frames: 10000

optim:
  lr: 0.0007
  critic_lr: 0.0007
  lr_schedule: constant       # the variants' limits are the comparison: no annealing
