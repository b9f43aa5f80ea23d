# The joblib launcher, one job at a time: an A3C job starts its `workers` Hogwild
# processes, which a joblib (loky) worker process cannot spawn. hydra/launcher=ray runs
# A3C jobs in parallel (+hydra.launcher.ray.remote.num_cpus=<workers>).
defaults:
  - joblib

n_jobs: 1
