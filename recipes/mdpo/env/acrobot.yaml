# @package _global_
# MDPO on Acrobot-v1 (tuned on seeds 0-4, docs/mdpo.md). Its episodes last up to 500
# steps and reward only at the goal, so each of 8 copies runs 256 steps per batch
# (config.yaml: 32 copies × 64 steps), with longer GAE traces and a critic fitted in
# 128-row minibatches: the critic is what finds the goal's value first.
env:
  id: Acrobot-v1
  num_envs: 8

loss:
  gae_lambda: 0.98

optim:
  minibatch: 512              # 4 policy steps per pass, 40 per batch
  critic_minibatch: 128       # 16 critic steps per pass, 160 per batch
