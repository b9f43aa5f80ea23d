# @package _global_
# A3C with ten times the default entropy weight: a fixed β keeps the policy further from
# deterministic, so the exact ρ(π) settles further below ρ* (recipes/a3c/compare_variants.py).
variant: a3c
loss:
  entropy_coeff: 0.1
