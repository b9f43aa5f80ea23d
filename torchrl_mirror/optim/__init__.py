"""Mirror descent and dual averaging as optimizer-like objects for TorchRL policies.

| seed | object |
|---|---|
| mirror descent, eq. 24: TRPO (eq. 42), MDPO, REPS (eq. 32) | :class:`MirrorDescent` (``mode=``) |
| dual averaging, eqs. 25–27: A3C (eq. 20) and Neu et al.'s fix (eq. 38) | :class:`DualAveraging` |
| TorchRL ``Trainer`` integration | :class:`MirrorDescentStepper`, :class:`DualAveragingStepper` |
| A3C's shared optimizer statistics | :func:`share_optimizer_state`, :func:`make_optimizer` |
| TRPO's linear algebra | :func:`conjugate_gradient`, :func:`kl_hessian_vector_product` |
"""

from torchrl_mirror.optim.conjugate_gradient import CGInfo, conjugate_gradient
from torchrl_mirror.optim.dual_averaging import DualAveraging
from torchrl_mirror.optim.fisher import flat_grad, kl_hessian_vector_product
from torchrl_mirror.optim.mirror_descent import (
    MODES,
    ClosedForm,
    MirrorDescent,
    Proximal,
    TrustRegion,
)
from torchrl_mirror.optim.shared import (
    OPTIMIZERS,
    load_shared_state_dict,
    make_optimizer,
    share_optimizer_state,
)
from torchrl_mirror.optim.steppers import DualAveragingStepper, MirrorDescentStepper

__all__ = [
    "MirrorDescent",
    "TrustRegion",
    "Proximal",
    "ClosedForm",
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
    "OPTIMIZERS",
]
