# @package _global_
# Baseline: the Dynamic Window Approach, holonomic.
defaults:
  - override /planner: dwa
