# Procedural family (research/world/families.py): the scenario is drawn from the run's seed.
# python -m research.run family=crossing seed=N
defaults:
  - base_family

name: crossing
