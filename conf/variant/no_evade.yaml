# @package _global_
# IAPF-MVVO+ without rule 6: MV's one-step fallback when nothing reachable is safe.
defaults:
  - override /planner: iapf_mvvo_plus
planner:
  plus:
    evade: false
