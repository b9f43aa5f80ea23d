# The joblib launcher, one job at a time: an A3C job starts its `workers` processes from
# the recipe script, which joblib's worker processes cannot do (recipes/a3c/config.yaml).
defaults:
  - joblib

n_jobs: 1
