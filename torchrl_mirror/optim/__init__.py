"""Mirror descent and dual averaging as optimizer-like objects for TorchRL policies.

| report | object |
|---|---|
| mirror descent, eq. 24: TRPO (eq. 42), MDPO, REPS (eq. 32) | :class:`TrustRegion`, |
| | :class:`Proximal`, :class:`ClosedForm`; :func:`MirrorDescent` (``mode=``) builds one |
| dual averaging, eqs. 25–27: A3C (eq. 20) and Neu et al.'s fix (eq. 38) | :class:`DualAveraging` |
| TorchRL ``Trainer`` integration | :class:`MirrorDescentStepper`, :class:`DualAveragingStepper` |
| A3C's shared optimizer statistics | :func:`share_optimizer_state`, :func:`make_optimizer` |
| resuming: state from a checkpoint, settings from the constructor | :func:`load_optimizer_state` |
| TRPO's linear algebra | :func:`conjugate_gradient`, :func:`kl_hessian_vector_product` |
| MDPO's annealed step size t_k (the penalty 1/t_k on D_C) | :class:`ProximalStepSize` |
| A3C's learning rate annealed over the run's frames (all workers) | :func:`progress_lr_decay` |
| TRPO's bound δ annealed over the run's frames | :class:`MaxKLSchedule` |
"""

from torchrl_mirror.optim.cg import CGInfo, conjugate_gradient
from torchrl_mirror.optim.closed_form import ClosedForm, ClosedFormSettings
from torchrl_mirror.optim.dual_averaging import DualAveraging
from torchrl_mirror.optim.fisher import flat_grad, kl_hessian_vector_product
from torchrl_mirror.optim.kl_schedule import KL_SCHEDULES, MaxKLSchedule
from torchrl_mirror.optim.lr_decay import LR_SCHEDULES, progress_lr_decay
from torchrl_mirror.optim.mirror_descent import MODES, MirrorDescent
from torchrl_mirror.optim.proximal import Proximal, ProximalSettings
from torchrl_mirror.optim.shared import (
    OPTIMIZERS,
    load_shared_state_dict,
    make_optimizer,
    share_optimizer_state,
)
from torchrl_mirror.optim.state import load_optimizer_state
from torchrl_mirror.optim.step_size import STEP_SIZE_KINDS, ProximalStepSize
from torchrl_mirror.optim.steppers import DualAveragingStepper, MirrorDescentStepper
from torchrl_mirror.optim.trust_region import TrustRegion, TrustRegionSettings
from torchrl_mirror.optim.update import PolicyUpdate

__all__ = [
    "ProximalStepSize",
    "STEP_SIZE_KINDS",
    "MirrorDescent",
    "PolicyUpdate",
    "TrustRegion",
    "TrustRegionSettings",
    "Proximal",
    "ProximalSettings",
    "ClosedForm",
    "ClosedFormSettings",
    "MODES",
    "DualAveraging",
    "MirrorDescentStepper",
    "DualAveragingStepper",
    "conjugate_gradient",
    "CGInfo",
    "kl_hessian_vector_product",
    "flat_grad",
    "share_optimizer_state",
    "make_optimizer",
    "load_shared_state_dict",
    "load_optimizer_state",
    "OPTIMIZERS",
    "LR_SCHEDULES",
    "progress_lr_decay",
    "KL_SCHEDULES",
    "MaxKLSchedule",
]
