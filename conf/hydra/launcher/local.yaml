# Every core of this machine, through research's own process-pool launcher
# (hydra_plugins/research_launcher: each worker gets Hydra's state once, not
# once per job as with hydra/launcher=joblib). n_jobs -1: every core.
# experiment=benchmark uses it; swap it with hydra/launcher=joblib,
# hydra/launcher=ray_local or hydra/launcher=ray_cluster.
defaults:
  - process_pool

n_jobs: -1
# run in each worker as it starts, while the sweep's configs are checked:
# rerun and the compiled planner code, loaded once per worker
warm_up: research.run.warm_up
