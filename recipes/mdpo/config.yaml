# MDPO on CartPole-v1: recipes/mdpo/train.py. Override any field with key=value, e.g.
#   python recipes/mdpo/train.py loss.kl_direction=forward collector.total_frames=50000
# and choose the run folder with hydra.run.dir=DIR (default outputs/mdpo/<date_time>).

defaults:
  - _self_
  - env: cartpole   # env=acrobot|cartpole|pendulum|minatar_breakout
  - override hydra/launcher: joblib  # --multirun: parallel jobs, one per core

seed: 0
device: auto                 # auto (CUDA when present, else CPU) | cpu | cuda
threads: 1                   # torch CPU threads (while collecting)
update_threads: null         # torch threads of the update (GAE, proximal epochs, critic fit):
                             # null (as threads) | 0 (one per core) | auto (0, but null for
                             # the jobs of a parallel --multirun, which share the cores;
                             # env=minatar_breakout sets it) | n. Separate runs started
                             # side by side: null

env:
  id: CartPole-v1            # any gymnasium id
  num_envs: 32               # copies stepped together in one SyncVectorEnv (each env group
                             # sets its own: env/*.yaml)
  normalize: none            # none | bounds: the observation's bounded coordinates onto [-1, 1]
  stagger_starts: false      # cut each training copy's first episode at a random length
                             # in the time limit (fixed-length episodes: Pendulum);
                             # torchrl_mirror/envs/staggered_start.py
  physics: auto              # auto: batched where the id has it, else gymnasium | batched:
                             # CartPole / Acrobot / Pendulum, all copies in one NumPy call,
                             # the same transitions bit for bit (envs/batched_physics.py) |
                             # gymnasium: each copy steps gymnasium's own code

collector:
  frames_per_batch: 2048     # frames per MDPO iteration, all copies together (CartPole: 1024)
  total_frames: 100000

model:
  policy: auto               # auto (from the action space) | categorical | gaussian
  hidden: [64, 64]           # policy MLP
  activation: tanh           # tanh | relu | elu
  scale: state_independent   # Gaussian σ: state_independent (one learned log σ) |
                             # state_dependent (the MLP outputs σ(s) beside the mean)
  critic_hidden: [64, 64]

loss:
  gamma: 0.99                # discount of the GAE advantages
  gae_lambda: 0.95
  kl_direction: forward      # forward: KL(π_k‖π), TRPO's direction, the default since
                             # 2026-12-21 (stable on more seeds: docs/mdpo.md) | reverse:
                             # KL(π‖π_k), on-policy MDPO's penalty and the unified view's
                             # D_C (eqs. 33-35)
  normalize_advantage: true

step_size:                   # t_k: the penalty on D_C is 1/t_k (Tomar et al. 2020)
  schedule: linear           # linear: t_k = initial · (1 − (k−1)/K), MDPO's | constant
  initial: 1.0               # t_0
  floor: 0.0                 # t_min: linear stops annealing there, so the penalty stays
                             # ≤ 1/t_min (0: none, MDPO's schedule)

optim:                       # base values (the first CartPole tuning, seeds 0-2); each env
                             # group sets its own over them (env/*.yaml, docs/mdpo.md)
  lr: 0.001                  # Adam on the policy (CartPole: 0.003)
  epochs: 10                 # passes over each batch (the proximal step's inner steps)
  minibatch: 1024            # rows per policy minibatch: 2 steps per pass (CartPole: 512)
  critic_lr: 0.001           # Adam on the value network (CartPole: 0.003)
  critic_epochs: 10          # (CartPole: 6)
  critic_minibatch: 512      # (CartPole: 256)
  lr_schedule: constant      # constant | linear: both Adam rates annealed to 0 over
                             # collector.total_frames (A3C's, CleanRL PPO's anneal_lr)

eval:
  interval_frames: 5000      # deterministic evaluation every this many frames (and at 0)
  episodes: 10               # episodes per evaluation, envs seeded 10000 + episodes·seed + i
  max_steps: 500             # step cap per evaluation episode
  policy: mode               # mode: the deterministic action (the protocol) | sample: π's draw

logger:
  backend: csv               # csv | tensorboard | wandb | mlflow | trackio | none
                             # (TorchRL's get_logger; those but csv need their package)
  project: torchrl_mirror    # the wandb / trackio project
  offline: true              # wandb: write locally, upload later with `wandb sync`

checkpoint:
  interval: 10               # iterations between checkpoints (0: only at the end)
  resume: null               # a checkpoint file, or a run's checkpoints/ folder

hydra:                       # where a run (and a --multirun sweep) writes its folders
  job:
    name: mdpo                # --help's title, the log file's name
  run:
    dir: outputs/mdpo/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/mdpo/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
