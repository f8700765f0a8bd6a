# @package _global_
# The paper's hybrid, as reproduced (planner=iapf_mvvo, its gains).
defaults:
  - override /planner: iapf_mvvo
