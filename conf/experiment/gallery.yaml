# @package _global_
# The problems of section 3.2.3 (Fig. 5-7): every planner on every gallery
# scenario, one seed.
#   python -m research.run -m experiment=gallery
# Runs land in runs/gallery/<scenario>/<planner>/.
defaults:
  - override /hydra/sweeper: grid  # checks one job per new value up front, not every job

hydra:
  job:
    config:
      override_dirname:
        # what the subdir names already; any other override gets a path part of its own
        exclude_keys: [experiment, overwrite, scenario, planner]
  sweep:
    dir: runs/gallery
    subdir: ${scenario.name}/${planner.name}${run_tag:${hydra.job.override_dirname}}
  sweeper:
    params:
      scenario: gravity_imbalance,local_minimum,oscillation,narrow_corridor,goal_near_obstacle,u_trap
      planner: apf,iapf,iapf_sa,iapf_mvvo,vo_tg,vo_mv
