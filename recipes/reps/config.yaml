# REPS on CartPole-v1: recipes/reps/train.py. Override any field with key=value, e.g.
#   python recipes/reps/train.py loss.epsilon=0.3 value.kind=fourier
# and choose the run folder with hydra.run.dir=DIR (default outputs/reps/<date_time>).

defaults:
  - _self_
  - env: cartpole   # env=acrobot|breakout|cartpole|cartpole_bellman|pendulum|riverswim
  - override hydra/launcher: joblib  # --multirun: parallel jobs, one per core

seed: 0
device: auto                 # auto (CUDA when present, else CPU) | cpu | cuda
threads: 1                   # torch CPU threads

env:
  id: CartPole-v1            # gymnasium classic control, ALE/... (config_atari), or
                             # finite/RiverSwim-6, finite/Garnet-...
  num_envs: 8                # copies stepped together in one SyncVectorEnv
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
  frames_per_batch: 4096     # N, the samples of q in each dual
  total_frames: 100000       # the benchmark target is ≥ 475 within 300k

model:
  policy: auto               # auto (from the action space) | categorical | gaussian
  hidden: [64, 64]           # policy MLP
  activation: tanh           # tanh | relu | elu
  initial_log_std: 0.0       # Gaussian policies only

value:                       # V(s) in the dual's Bellman errors
  kind: fourier              # polynomial: [o, o², 1] | fourier: random Fourier features
                             # | mlp: a small network | tabular: one weight per state (finite/...)
  fourier_features: 128
  length_scale: 1.0
  hidden: [64, 64]           # kind=mlp
  critic_lr: 0.001           # loss.form=advantage: V is GAE's critic, fitted by Adam on
  critic_epochs: 10          # the regression loss (passes over each batch,
  critic_minibatch: 128      # minibatch size)

loss:
  epsilon: 0.5               # ε, the bound on D_S(μ‖q) per iteration
  form: bellman              # bellman: δ = r + γV(s') − V(s) | returns: δ = G − V(s) (episodic)
                             # | advantage: δ = GAE Â with V a regression critic (V-MPO's E-step)
  gae_lambda: 0.95           # λ of GAE (loss.form=advantage)
  discount: 1.0              # γ; 1.0 is the average-reward form (V(s') = 0 after termination)
  next_value: sample         # sample: the sampled s' | state_action_mean: r + γV(s') averaged
                             # over samples with the same (s, a) (discrete s; no Jensen bias)

optim:
  dual_iterations: 50        # L-BFGS iterations on V per round
  dual_rounds: 4             # rounds of (η_P by bisection to KL = ε, V by L-BFGS)
  fit_steps: 200             # Adam steps of the weighted maximum-likelihood policy fit
  fit_lr: 0.01
  min_ess: 0.01              # warn when the weights' effective sample size falls below this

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
    name: reps                # --help's title, the log file's name
  run:
    dir: outputs/reps/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/reps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
