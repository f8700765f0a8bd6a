# Every core of this machine, through Hydra's joblib launcher (n_jobs -1 is
# joblib's "all cores"). experiment=benchmark uses it; swap it with
# hydra/launcher=ray_local or hydra/launcher=ray_cluster.
defaults:
  - joblib

n_jobs: -1
