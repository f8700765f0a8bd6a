# @package _global_
# IAPF-MVVO+ with the Improved APF's field gains of the paper (conf/gains/iapf.yaml).
defaults:
  - override /planner: iapf_mvvo_plus
  - override /gains: iapf
