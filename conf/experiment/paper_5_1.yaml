# @package _global_
# Paper 5.1 (Fig. 9, 10): iapf, iapf_sa and iapf_mvvo on the two-static-obstacle
# trap. SA is stochastic, so every planner runs over the seeds below (the
# grid sweeper takes the cartesian product; iapf and iapf_mvvo are
# deterministic and give the same episode for every seed, which the figures
# use as a check).
#   python -m research.run -m experiment=paper_5_1
# Runs land in runs/paper_5_1/<planner>/seed_<seed>/ (episode.rrd, metrics.json).
defaults:
  - override /scenario: two_static
  - override /hydra/sweeper: grid  # checks one job per new value up front, not every job

hydra:
  job:
    config:
      override_dirname:
        # what the subdir names already; any other override gets a path part of its own
        exclude_keys: [experiment, overwrite, planner, seed]
  sweep:
    dir: runs/paper_5_1
    subdir: ${planner.name}/seed_${seed}${run_tag:${hydra.job.override_dirname}}
  sweeper:
    params:
      planner: iapf,iapf_sa,iapf_mvvo
      seed: range(0,8)
