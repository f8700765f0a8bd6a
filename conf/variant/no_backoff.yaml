# @package _global_
# IAPF-MVVO+ without rule 5: the fixed minimum dwell in MVVO.
defaults:
  - override /planner: iapf_mvvo_plus
planner:
  plus:
    backoff: false
