# @package _global_
# The benchmark: every planner on every procedural family, many seeds, in one
# command, on every core, with a progress line after each job. circle_crossing
# walks reactive agents (ORCA) across the robot's way; antipodal swaps four
# robots, each running the planner.
#   python -m research.run -m experiment=benchmark
#   python -m research.aggregate runs/benchmark
# Runs land in runs/benchmark/<family>/<planner>/seed_<seed>/. Smaller:
# add seed='range(0,3)'; fewer planners: planner=iapf,iapf_mvvo. On Ray:
# hydra/launcher=ray_local (or ray_cluster). planner=orca needs the optional
# extra (pip install -e ".[orca]"); without it its jobs fail with that message
# and the aggregation lists them.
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
  sweep:
    dir: runs/benchmark
    subdir: ${family.name}/${planner.name}/seed_${seed}${run_tag:${hydra.job.override_dirname}}
  sweeper:
    params:
      family: random_clutter,crossing,crowd,traps,corridor,circle_crossing,antipodal
      planner: apf,iapf,iapf_sa,iapf_mvvo,vo_tg,vo_mv,dwa,orca
      seed: range(0,20)
