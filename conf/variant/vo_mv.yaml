# @package _global_
# Baseline: the pure MV Velocity Obstacle planner (section 2.3.2).
defaults:
  - override /planner: vo_mv
