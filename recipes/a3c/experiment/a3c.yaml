# @package _global_
# A3C as Mnih et al. run it: one step per rollout on the surrogate + β H, β fixed at the
# config's value. One of the three runs of recipes/a3c/compare_variants.py:
#   python recipes/a3c/train.py -cn config_garnet -m +experiment=a3c,a3c_high_entropy,dual_averaging
variant: a3c
