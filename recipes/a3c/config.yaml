# A3C on CartPole-v1: recipes/a3c/train.py. Override any field with key=value, e.g.
#   python recipes/a3c/train.py workers=1 variant=dual_averaging optim.name=adam
# and choose the run folder with hydra.run.dir=DIR (default outputs/a3c/<date_time>).

defaults:
  - _self_
  - env: cartpole   # env=acrobot|breakout|cartpole|garnet
  - override hydra/launcher: joblib_one_job  # --multirun: joblib, one job at a time (a
                                            # job spawns its workers); or hydra/launcher=ray

seed: 0
device: cpu                  # the workers and the learner run on the CPU (shared memory)
threads: 1                   # torch CPU threads of the parent (each worker uses one)

backend: hogwild             # hogwild: torch.multiprocessing workers, lock-free updates
                             # ray: TorchRL's Ray collector (async) feeding one learner
workers: 2                   # asynchronous workers
variant: a3c                 # a3c: one step per rollout on surrogate + β H, β fixed
                             # dual_averaging: Neu et al.'s fix (inner steps, growing η_k)

env:
  id: CartPole-v1
  num_envs: 16               # environments per worker, stepped as one batch (1 as in the
                             # paper; benchmarks/results/a3c_reward_scale_tuning)
  reward_scale: 0.1          # the learner reads 0.1·r (TorchRL's RewardScaling; training
                             # envs only, returns are reported unscaled): the critic's
                             # targets O(1) instead of O(100); 1.0 turns it off
  grayscale: emulator        # ALE ids: emulator (ALE renders grayscale) | transform
                             # (RGB frames → TorchRL GrayScale); torchrl_mirror/envs/atari.py
  stagger_starts: false      # cut each training copy's first episode at a random length
                             # in the time limit (fixed-length episodes: Pendulum);
                             # torchrl_mirror/envs/staggered_start.py
  physics: auto              # auto: batched where the id has it, else gymnasium | batched:
                             # CartPole / Acrobot / Pendulum, all copies in one NumPy call,
                             # the same transitions bit for bit (envs/batched_physics.py) |
                             # gymnasium: each copy steps gymnasium's own code

collector:
  t_max: 5                   # rollout length per update (the paper's t_max)
  total_frames: 500000

model:
  policy: auto
  hidden: [64, 64]
  activation: tanh
  critic_hidden: [64, 64]

loss:
  gamma: 0.99
  estimator: nstep           # nstep: t_max-step returns (GAE with λ = 1) | gae
  gae_lambda: 0.95           # estimator=gae
  entropy_coeff: 0.01        # β (variant=a3c; dual_averaging sets 1/η_k instead)

dual_averaging:              # variant=dual_averaging
  schedule: linear           # η_k = scale · k (linear) | constant | geometric
  scale: 10.0
  inner_steps: 5             # optimizer steps per rollout's subproblem
  soft_returns: true         # returns of r − log π / η_k (needed for the fixed point)

optim:
  name: rmsprop              # rmsprop (shared statistics, as in A3C) | adam
  lr: 0.002                  # (sb3 A2C's default is 7e-4; 2e-3 is tuned here for
  critic_lr: 0.002           #  16 envs per worker, seeds 0-4)
  lr_schedule: linear        # linear: both rates annealed to 0 over collector.total_frames
                             # (all workers' frames; the A3C paper's schedule) | constant
  eps: 0.00001
  max_grad_norm: 0.5

eval:
  interval_frames: 5000
  episodes: 10
  max_steps: 500
  policy: mode               # mode: the deterministic action (the protocol) | sample: π's draw

logger:
  backend: csv               # csv | tensorboard | wandb | mlflow | trackio | none
                             # (TorchRL's get_logger; those but csv need their package)
  project: torchrl_mirror    # the wandb / trackio project
  offline: true              # wandb: write locally, upload later with `wandb sync`

checkpoint:
  interval_frames: 50000     # frames between checkpoints (0: only at the end)
  resume: null               # a checkpoint file, or a run's checkpoints/ folder

hydra:                       # where a run (and a --multirun sweep) writes its folders
  job:
    name: a3c                # --help's title, the log file's name
  run:
    dir: outputs/a3c/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/a3c/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
