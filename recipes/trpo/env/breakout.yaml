# @package _global_
# The report's setup (§4.2.3): ALE/Breakout-v5 grayscale frames (rendered so by ALE) →
# LinearResize (ToTensorImage → Resize(64, 64) → flatten, as two matmuls) → a 4096-vector
# (env.grayscale=transform: RGB → ToTensorImage → TorchRL's GrayScale → Resize → flatten);
# policy: one 64-unit layer and a softmax over the actions (262,468 parameters on
# Breakout). Space Invaders: env.id=ALE/SpaceInvaders-v5.
# The gymnasium backend (one gymnasium ALE env per copy, stepped in Python): its
# checkpoints save the emulators, so a resume is exact, and sampling=vine runs on it.
# config_atari is env=breakout_native, the same setup on ale-py's C++ vector env.
env:
  id: ALE/Breakout-v5          # v5: frame skip 4, sticky actions 0.25, full action set off
  num_envs: 8

collector:
  frames_per_batch: 4096       # agent steps (each is 4 emulator frames)
  total_frames: 2000000

model:
  hidden: [64]                 # the report's single 64-unit layer
  activation: tanh             # the report does not say; tanh is our choice
  critic_hidden: [64]

loss:
  gamma: 0.99
  gae_lambda: 0.95

optim:
  max_kl: 0.01
  critic_epochs: 3
  critic_minibatch: 512

eval:
  interval_frames: 100000
  episodes: 4
  max_steps: 10000
  policy: sample               # the sampled policy: Breakout waits for FIRE after each lost
                               # life, and a mode that is not FIRE never serves (docs/trpo.md)

checkpoint:
  interval: 20
