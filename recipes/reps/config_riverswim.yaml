# REPS on a known finite MDP: the average-reward form exactly (continuing env, γ = 1),
# tabular policy and V; evaluation is the exact average reward ρ(π), and summary.json
# records ρ* (HiGHS) and the relative gap.
#   python recipes/reps/train.py --config-name config_riverswim
#   python recipes/reps/train.py --config-name config_riverswim env.id=finite/Garnet-20-4-3-s0
# The same as env=riverswim: recipes/reps/env/riverswim.yaml holds the settings.
defaults:
  - config
  - override env: riverswim
  - _self_
