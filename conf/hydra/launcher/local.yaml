# Every core of this machine, through research's own process-pool launcher
# (hydra_plugins/research_launcher: workers forked from the launching
# process, which hold Hydra's state from their start instead of receiving it
# pickled with every job as with hydra/launcher=joblib). n_jobs -1: every core.
# experiment=benchmark uses it; swap it with hydra/launcher=joblib,
# hydra/launcher=ray_local or hydra/launcher=ray_cluster.
defaults:
  - process_pool

n_jobs: -1
# run in each worker as it starts, while the sweeper checks the sweep's
# configs: rerun and the compiled planner code, loaded once per worker
warm_up: research.run.warm_up
