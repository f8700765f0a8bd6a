# ORCA through RVO2 (van den Berg et al. 2011), a baseline; needs the optional
# extra: pip install -e ".[orca]". ORCAConfig holds its parameters.
defaults:
  - base_orca

name: orca
