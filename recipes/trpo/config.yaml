# TRPO on CartPole-v1: recipes/trpo/train.py. Override any field with key=value, e.g.
#   python recipes/trpo/train.py loss.kl_direction=reverse collector.total_frames=50000
# and choose the run folder with hydra.run.dir=DIR (default outputs/trpo/<date_time>).

defaults:
  - _self_
  - env: cartpole   # env=acrobot|breakout|breakout_native|cartpole|pendulum|
                    # minatar_breakout (each group sets its env's tuned settings over
                    # this file's base values)
  - preset: none   # preset=fast|sample_efficient|none
  - override hydra/launcher: joblib  # --multirun: parallel jobs, one per core

seed: 0
device: auto                 # auto (CUDA when present, else CPU) | cpu | cuda
threads: 1                   # torch CPU threads (while collecting)
update_threads: null         # torch threads of the update (GAE, TRPO step, critic fit), when
                             # the emulators wait: null (as threads) | 0 (one per core, all
                             # of them; env.emulator_threads=0 leaves one) | auto (0, but
                             # null for the jobs of a parallel --multirun, which share the
                             # cores; env=breakout_native and minatar_breakout set it) | n.
                             # Separate runs started side by side: null

env:
  id: CartPole-v1            # any gymnasium id; ALE/... ids get the report's pixel pipeline.
                             # env.id=X alone keeps the cartpole group's settings (128
                             # copies, tuned for CartPole): prefer env=<group>, or add
                             # preset=sample_efficient for config.yaml's base values
  num_envs: 8                # copies stepped together in one SyncVectorEnv (the base value;
                             # env/cartpole.yaml, the default, sets 128)
  grayscale: emulator        # ALE ids: emulator (ALE renders grayscale) | transform
                             # (RGB frames → TorchRL GrayScale); torchrl_mirror/envs/atari.py
  backend: gymnasium         # ALE ids: gymnasium (a gym.make per copy, stepped in Python) |
                             # ale_vector (ale-py's C++ AtariVectorEnv, v5 semantics set
                             # explicitly); torchrl_mirror/envs/ale_vector.py
  emulator_threads: 0        # ale_vector's C++ threads (0: one per core but one, ≥ 1)
  stagger_starts: false      # cut each training copy's first episode at a random length
                             # in the time limit, so fixed-length episodes (Pendulum) do not
                             # stay in phase; torchrl_mirror/envs/staggered_start.py
  physics: auto              # auto: batched where the id has it, else gymnasium | batched:
                             # CartPole / Acrobot / Pendulum, all copies in one NumPy call,
                             # the same transitions bit for bit (envs/batched_physics.py) |
                             # gymnasium: each copy steps gymnasium's own code

collector:
  frames_per_batch: 1024     # frames per TRPO iteration, all copies together (CartPole: 4096)
  total_frames: 100000
  backend: local             # local (one process) | ray (TorchRL's Ray collector, sync)
  num_collectors: 2          # Ray workers when backend=ray
  interleave: 1              # local: 1 (TorchRL's Collector) | G > 1: the copies in G envs
                             # stepped in turn, one group's emulators running while the
                             # policy acts on the next (InterleavedCollector; with
                             # env.backend=ale_vector, whose step can run in C++ meanwhile)

sampling: single_path        # single_path: trajectories + GAE (TorchRL collector)
                             # vine: rollout set, every action tried, short branches (TRPO §5.2)
vine:                        # used when sampling=vine (classic-control envs)
  n_states: 64               # rollout-set states per iteration
  rollout_length: 30         # steps per branch, the first being the tried action
  stride: 4                  # trunk steps between rollout-set states

model:
  policy: auto               # auto (from the action space) | categorical | gaussian
  hidden: [64, 64]           # policy MLP
  activation: tanh           # tanh | relu | elu
  critic_hidden: [64, 64]

loss:
  gamma: 0.99                # discount of the GAE advantages
  gae_lambda: 0.98
  kl_direction: forward      # forward: KL(π_old‖π), original TRPO (eq. 42)
                             # reverse: KL(π‖π_old), the unified view's D_C (eqs. 33-35)
  normalize_advantage: true

optim:
  max_kl: 0.01               # δ, the trust region's bound on the mean KL
  max_kl_schedule: constant  # constant | linear: δ annealed to max_kl_final over the
                             # run's frames (torchrl_mirror/optim/kl_schedule.py)
  max_kl_final: null         # δ at the last frame with max_kl_schedule=linear
  cg_iterations: 10          # conjugate-gradient iterations (Fisher-vector products)
  cg_damping: 0.1            # F + λI
  fisher_stride: 1           # the Fisher-vector products on every k-th row (1: all)
  backtrack_ratio: 0.8
  max_backtracks: 10
  critic_lr: 0.001           # Adam on the value network (CartPole: 0.003)
  critic_epochs: 10          # passes over each batch (CartPole: 6)
  critic_minibatch: 128      # (CartPole: 256)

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
    name: trpo                # --help's title, the log file's name
  run:
    dir: outputs/trpo/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/trpo/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
