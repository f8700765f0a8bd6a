# @package _global_
# IAPF-MVVO+ without rule 3: the gains' proportional force -> velocity map.
defaults:
  - override /planner: iapf_mvvo_plus
planner:
  plus:
    speed_rule: force
