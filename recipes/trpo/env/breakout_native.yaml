# @package _global_
# env=breakout (the report's setup) on the native backend: ale-py's C++ AtariVectorEnv as
# one TorchRL env (env.backend=ale_vector) and the copies in two groups stepped in turn,
# one group's emulators running while the policy acts on the other (collector.interleave).
# The update (GAE, TRPO step, critic fit) runs on every core (update_threads=auto: 0, or
# null for the jobs of a parallel --multirun), while the emulators wait for the next
# batch. On the 2-core Intel machine: collection 82% of raw one-thread stepping against 67% for ale_vector alone, and a 2M-frame forward-KL run,
# seed 0, within the three gymnasium seeds' spread; on the 2-core AMD machine, Breakout
# training 1.29x and 1.41x the gymnasium backend's frames/s in two runs (docs/trpo.md, item 11).
# config_atari's default since its 2M-frame runs matched the gymnasium backend's. ale-py
# cannot save its emulators, so a resume starts new episodes (the networks, optimizers
# and RNGs resume exactly), and sampling=vine needs the gymnasium backend: env=breakout.
#   python recipes/trpo/train.py env=breakout_native
defaults:
  - breakout

env:
  backend: ale_vector

collector:
  interleave: 2

update_threads: auto   # the update on every core (in a --multirun the jobs share them): the
                       # emulators wait for it (docs/trpo.md)
