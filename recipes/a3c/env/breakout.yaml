# @package _global_
# A3C on Breakout with the report's setup (§4.2.3): 64×64 grayscale frames, flattened (ALE
# grayscale → LinearResize: ToTensorImage → Resize(64, 64) as two matmuls;
# env.grayscale=transform for RGB →
# ToTensorImage → GrayScale → Resize), and one 64-unit hidden layer with a softmax.
#   python recipes/a3c/train.py --config-name config_atari
#   python recipes/a3c/train.py --config-name config_atari env.id=ALE/SpaceInvaders-v5
env:
  id: ALE/Breakout-v5          # v5: frame skip 4, sticky actions 0.25
  num_envs: 1                  # one emulator per worker, as in the paper
  # config.yaml's 16 envs per worker, reward scale 0.1 and learning rate 2e-3 are tuned
  # for CartPole; this env keeps the settings it was run with before 2026-12-18
  reward_scale: 1.0

collector:
  t_max: 5
  total_frames: 2000000        # agent steps (each is 4 emulator frames)

model:
  hidden: [64]                 # the report's single 64-unit layer
  activation: tanh             # the report does not say; tanh is our choice
  critic_hidden: [64]

optim:
  lr: 0.0007
  critic_lr: 0.0007
  max_grad_norm: 40.0          # the A3C paper's clipping

eval:
  interval_frames: 100000
  episodes: 4
  max_steps: 10000
  policy: sample               # the sampled policy: Breakout waits for FIRE after each lost
                               # life, and a mode that is not FIRE never serves (docs/trpo.md)

checkpoint:
  interval_frames: 200000
