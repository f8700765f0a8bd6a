# Procedural family (research/world/families.py): the scenario is drawn from the run's seed.
# python -m research.run family=symmetric_trap seed=N
# The paper's 5.1 drawn: two equal discs mirrored about the start-goal line in
# front of the goal, closer together than the robot is wide (the local minimum
# of conf/scenario/two_static.yaml, whose discs are 0.6 m).
defaults:
  - base_family

name: symmetric_trap
radius_min: 0.4
radius_max: 0.8
max_time: 150.0   # [s] as two_static: long enough for IAPF-SA, which escapes by a random walk
