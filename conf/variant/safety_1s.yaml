# @package _global_
# IAPF-MVVO+ with the paper hybrid's 1 s collision-risk horizon instead of 8 s.
defaults:
  - override /planner: iapf_mvvo_plus
planner:
  hybrid:
    safety_horizon: 1.0
