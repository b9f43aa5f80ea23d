"""TorchRL LossModules for the regularizers of the unified view and the surrogate.

| report | module |
|---|---|
| R_C (eq. 29), A3C's entropy term | :class:`ConditionalEntropyLoss` |
| D_C (eq. 31), TRPO / MDPO's KL, both directions | :class:`ConditionalDivergenceLoss` |
| D_S (eq. 30) in sample form: the REPS dual (eq. 32) | :class:`REPSDualLoss` |
| R_S (eq. 28) on finite state spaces | :class:`ShannonEntropyLoss` |
| the surrogate (eqs. 11, 43) and a critic | :class:`SurrogateLoss`, :class:`CriticLoss` |

The math lives in :mod:`torchrl_mirror.objectives.functional`; feature maps for linear
value functions in :mod:`torchrl_mirror.objectives.features`.
"""

from torchrl_mirror.objectives.common import shared_current_dist
from torchrl_mirror.objectives.conditional_divergence import (
    KL_DIRECTIONS,
    ConditionalDivergenceLoss,
)
from torchrl_mirror.objectives.conditional_entropy import ConditionalEntropyLoss
from torchrl_mirror.objectives.features import (
    IdentityFeatures,
    PolynomialFeatures,
    RandomFourierFeatures,
    linear_value_network,
)
from torchrl_mirror.objectives.reps_dual import REPSDualLoss
from torchrl_mirror.objectives.shannon_entropy import ShannonEntropyLoss
from torchrl_mirror.objectives.surrogate import CriticLoss, SurrogateLoss

__all__ = [
    "ConditionalEntropyLoss",
    "ConditionalDivergenceLoss",
    "KL_DIRECTIONS",
    "REPSDualLoss",
    "ShannonEntropyLoss",
    "SurrogateLoss",
    "CriticLoss",
    "IdentityFeatures",
    "PolynomialFeatures",
    "RandomFourierFeatures",
    "linear_value_network",
    "shared_current_dist",
]
