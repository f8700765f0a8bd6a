# @package _global_
# IAPF-MVVO+ without rule 4: no progress detector (nor escalation) in MVVO mode.
defaults:
  - override /planner: iapf_mvvo_plus
planner:
  plus:
    mvvo_stuck: false
