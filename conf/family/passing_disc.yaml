# Procedural family (research/world/families.py): the scenario is drawn from the run's seed.
# python -m research.run family=passing_disc seed=N
# The paper's 5.2 drawn: two static discs beside the start-goal line and a
# larger disc (radius_max to 4/3 radius_max) crossing it while the robot
# travels (conf/scenario/static_and_moving.yaml: static 0.6 m, moving 0.8 m at 0.3 m/s).
defaults:
  - base_family

name: passing_disc
radius_min: 0.4
radius_max: 0.6
speed_min: 0.2    # [m/s] around static_and_moving's 0.3
speed_max: 0.4
max_time: 150.0   # [s] as static_and_moving
