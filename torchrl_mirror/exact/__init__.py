"""The unified view on known finite MDPs: exact evaluation, LP optimum, and exact mirror
descent / dual averaging steps (float64 torch).

See ``docs/theory.md`` for the map from the report's equations to these functions.
"""

from torchrl_mirror.exact.mdp import FiniteMDP, LPSolution, PolicyEvaluation
from torchrl_mirror.exact.regularizers import (
    D_C,
    D_S,
    R_C,
    R_S,
    conditional_divergence,
    conditional_regularizer,
    policy_of,
    shannon_divergence,
    shannon_regularizer,
)
from torchrl_mirror.exact.reps import RepsDualSolution, reps_dual, solve_reps_dual
from torchrl_mirror.exact.schedules import SCHEDULE_KINDS, CumulativeSchedule, StepSizeSchedule
from torchrl_mirror.exact.soft_bellman import SoftBellmanSolution, solve_soft_bellman
from torchrl_mirror.exact.steps import (
    DIVERGENCES,
    dual_averaging_step,
    linearized_step,
    mirror_descent_step,
)
from torchrl_mirror.exact.trace import METHODS, OptimalityTrace, optimality_trace

__all__ = [
    "FiniteMDP",
    "LPSolution",
    "PolicyEvaluation",
    "R_S",
    "R_C",
    "D_S",
    "D_C",
    "shannon_regularizer",
    "conditional_regularizer",
    "shannon_divergence",
    "conditional_divergence",
    "policy_of",
    "reps_dual",
    "solve_reps_dual",
    "RepsDualSolution",
    "solve_soft_bellman",
    "SoftBellmanSolution",
    "mirror_descent_step",
    "dual_averaging_step",
    "linearized_step",
    "DIVERGENCES",
    "StepSizeSchedule",
    "CumulativeSchedule",
    "SCHEDULE_KINDS",
    "METHODS",
    "OptimalityTrace",
    "optimality_trace",
]
