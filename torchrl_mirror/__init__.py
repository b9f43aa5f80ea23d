"""torchrl_mirror: REPS, TRPO and A3C as mirror descent and dual averaging on one convex
problem, for TorchRL.

Subpackages: :mod:`~torchrl_mirror.exact` (the theory on known finite MDPs, to machine
precision), :mod:`~torchrl_mirror.objectives` (the regularizers and surrogates as TorchRL
``LossModule``\\ s), :mod:`~torchrl_mirror.optim` (mirror descent, dual averaging, Trainer
steppers), :mod:`~torchrl_mirror.envs` (environments, the vine, runtime env state),
:mod:`~torchrl_mirror.training` (what the recipes share: config, checkpoints, evaluation).
"""

__version__ = "0.1.0"
