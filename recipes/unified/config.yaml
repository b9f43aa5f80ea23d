# The five exact methods of the unified view on known MDPs (recipes/unified/run.py).
# Override any field on the command line, e.g.
#   python recipes/unified/run.py schedule.kind=geometric schedule.step_size=4 n_iterations=15

mdps: [garnet, river_swim]   # which of the MDPs below to run, one panel each

garnet:                      # FiniteMDP.garnet: random sparse MDP with a uniform teleport
  n_states: 50
  n_actions: 5
  branching: 3               # next states per (x, a)
  seed: 0
  teleport: 0.05             # probability of a uniform jump; makes every policy ergodic

river_swim:                  # FiniteMDP.river_swim: hard exploration chain
  n_states: 6

methods: [reps, trpo_exact, trpo_linearized, da_conditional, da_shannon]

schedule:                    # η_k of the mirror-descent methods (reps, trpo_*): the k-th step
  kind: geometric            # constant | linear | geometric
  step_size: 1.0             # η_1 (an inverse temperature; the report's η is 1/step_size)
  ratio: 2.0                 # growth factor when kind=geometric

da_schedule:                 # η_k of the dual-averaging methods: the weight of the k-th problem
  kind: cumulative           # cumulative: η_k = Σ_{j≤k} schedule(j), which makes DA retrace MD
  step_size: 1.0             #   exactly (the unified view's equivalence, visible in the plot);
  ratio: 2.0                 #   or constant | linear | geometric with these two fields

n_iterations: 20
target_gap: 1.0e-6           # the table reports the first k with ρ* − ρ(π_k) ≤ target_gap

hydra:
  run:
    dir: outputs/unified/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
