# @package _global_
# IAPF-MVVO+ with every rule on (conf/planner/iapf_mvvo_plus.yaml).
defaults:
  - override /planner: iapf_mvvo_plus
