# @package _global_
# IAPF-MVVO+ without rule 1: the paper's cones, never cut at the goal.
defaults:
  - override /planner: iapf_mvvo_plus
planner:
  vo:
    goal_truncation: false
