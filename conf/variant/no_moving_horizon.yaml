# @package _global_
# IAPF-MVVO+ without rule 2: every moving disc's cone, however far out of reach.
defaults:
  - override /planner: iapf_mvvo_plus
planner:
  vo:
    moving_horizon: .inf
