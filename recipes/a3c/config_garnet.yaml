# A3C on a known finite MDP, evaluated exactly (ρ(π)), with tabular actor and critic:
# where the two variants differ. A3C keeps β fixed (and its iteration has no known
# limit); Neu et al.'s dual averaging lets the regularization 1/η_k vanish.
#   python recipes/a3c/train.py --config-name config_garnet variant=a3c
#   python recipes/a3c/train.py --config-name config_garnet variant=dual_averaging
# The same as env=garnet: recipes/a3c/env/garnet.yaml holds the settings.
defaults:
  - config
  - override env: garnet
  - _self_
