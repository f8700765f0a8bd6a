# @package _global_
# Robustness: every planner on a static and a moving family, as the robot's
# sensing gets noisier and with a unicycle instead of the holonomic disc.
#   python -m research.run -m experiment=robustness
#   python -m research.aggregate runs/robustness     # robustness.png: success and collisions vs noise
# The noise is on the measured obstacle centres (sensing.position_std [m]);
# the planners get velocities estimated from them by finite differences, so
# the velocity error per axis is sqrt(2) position_std / dt: 0, 0.07, 0.14,
# 0.28 and 0.57 m/s at dt = 0.05 s, from nothing to more than the obstacles'
# speeds (0.1-0.4 m/s); the position error stays under 2 cm. Level 0 is the
# finite difference of exact positions (exact from the second step on).
# Runs land in runs/robustness/<kinematics>/<family>/<planner>/noise_<std>/seed_<seed>/.
# docs/robustness.md reads the result. Smaller: seed='range(0,3)'.
defaults:
  - override /hydra/launcher: local
  - override /hydra/sweeper: grid  # checks one job per new value up front, not every job
  # the family the sweep composes with (each job sets its own), so that an
  # override family.KEY=VALUE reaches every family of the sweep
  - override /family: random_clutter

sensing:
  velocity: finite_difference

hydra:
  job:
    config:
      override_dirname:
        # what the subdir names already; any other override gets a path part of its own
        exclude_keys: [experiment, overwrite, family, planner, seed, sensing.position_std, robot.kinematics]
  sweep:
    dir: runs/robustness
    subdir: ${robot.kinematics}/${family.name}/${planner.name}/noise_${sensing.position_std}/seed_${seed}${run_tag:${hydra.job.override_dirname}}
  sweeper:
    params:
      robot.kinematics: holonomic,unicycle
      family: random_clutter,crossing
      planner: apf,iapf,iapf_sa,iapf_mvvo,iapf_mvvo_plus,vo_tg,vo_mv,dwa,orca
      sensing.position_std: 0.0,0.0025,0.005,0.01,0.02
      seed: range(0,20)
