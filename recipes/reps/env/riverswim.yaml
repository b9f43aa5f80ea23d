# @package _global_
# REPS on a known finite MDP: the average-reward form exactly (continuing env, γ = 1),
# tabular policy and V; evaluation is the exact average reward ρ(π), and summary.json
# records ρ* (HiGHS) and the relative gap.
#   python recipes/reps/train.py --config-name config_riverswim
#   python recipes/reps/train.py --config-name config_riverswim env.id=finite/Garnet-20-4-3-s0
env:
  id: finite/RiverSwim-6
  num_envs: 16

collector:
  frames_per_batch: 4096
  total_frames: 200000

model:
  hidden: []                  # tabular softmax policy: logits = W · one_hot(x)

value:
  kind: tabular

loss:
  epsilon: 0.5
  discount: 1.0
  next_value: state_action_mean   # the empirical model's E[V(s')]: removes the Jensen bias

eval:
  interval_frames: 4096
