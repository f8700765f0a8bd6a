# @package _global_
# The safety record: every planner on every procedural family (obstacles at
# constant velocity, below the robot's max_speed), 20 seeds each, two jobs at
# a time.
#   python -m research.run -m experiment=safety
#   python -m research.summary runs/safety
# Runs land in runs/safety/<family>/<planner>/seed_<seed>/.
defaults:
  - override /hydra/launcher: local
  - override /hydra/sweeper: grid  # checks one job per new value up front, not every job
  # the family the sweep composes with (each job sets its own), so that an
  # override family.KEY=VALUE reaches every family of the sweep
  - override /family: random_clutter

hydra:
  job:
    config:
      override_dirname:
        # what the subdir names already; any other override gets a path part of its own
        exclude_keys: [experiment, overwrite, family, planner, seed]
  launcher:
    n_jobs: 2
  sweep:
    dir: runs/safety
    subdir: ${family.name}/${planner.name}/seed_${seed}${run_tag:${hydra.job.override_dirname}}
  sweeper:
    params:
      family: random_clutter,crossing,crowd,traps,corridor
      planner: apf,iapf,iapf_sa,iapf_mvvo,vo_tg,vo_mv
      seed: range(0,20)
