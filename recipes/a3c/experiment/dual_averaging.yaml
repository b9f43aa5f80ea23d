# @package _global_
# Neu et al.'s dual averaging: each rollout's subproblem solved with a growing η_k, so the
# regularization 1/η_k vanishes (recipes/a3c/compare_variants.py).
variant: dual_averaging
