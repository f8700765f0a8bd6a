# Procedural family (research/world/families.py): the scenario is drawn from the run's seed.
# python -m research.run family=corridor seed=N
defaults:
  - base_family

name: corridor
