# @package _global_
# IAPF-MVVO+ without rule 7: moving discs' cones with the common margin only.
defaults:
  - override /planner: iapf_mvvo_plus
planner:
  vo:
    moving_margin: 0.0
