# @package _global_
# Baseline: ORCA through RVO2 (needs the optional extra, pip install -e ".[orca]").
defaults:
  - override /planner: orca
