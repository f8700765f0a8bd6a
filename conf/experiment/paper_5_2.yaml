# @package _global_
# Paper 5.2 (Fig. 11, 12): the same three planners with two static obstacles
# and one moving obstacle, where IAPF is not trapped but crawls.
#   python -m research.run -m experiment=paper_5_2
# Runs land in runs/paper_5_2/<planner>/seed_<seed>/.
defaults:
  - override /scenario: static_and_moving
  - override /hydra/sweeper: grid  # checks one job per new value up front, not every job

hydra:
  job:
    config:
      override_dirname:
        # what the subdir names already; any other override gets a path part of its own
        exclude_keys: [experiment, overwrite, planner, seed]
  sweep:
    dir: runs/paper_5_2
    subdir: ${planner.name}/seed_${seed}${run_tag:${hydra.job.override_dirname}}
  sweeper:
    params:
      planner: iapf,iapf_sa,iapf_mvvo
      seed: range(0,8)
