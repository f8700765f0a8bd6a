# Section 3.2.3, gravity imbalance (Fig. 5): the goal is far, so eq. 10's
# attraction (growing with the distance) dominates the repulsion near an
# obstacle on the way. The robot here is fast and brakes gently (2 m/s,
# 1 m/s^2: 2 m to stop), so when eq. 12's repulsion finally wins, a few
# centimetres from the surface, it is too late to stop.
# Expected: apf collides with the obstacle; iapf (bounded attraction, eq. 14)
# slows early and goes around it to the goal.
name: gravity_imbalance
robot:
  start: [0.0, 0.0]
  radius: 0.2
  max_speed: 2.0
  max_accel: 1.0
goal:
  position: [20.0, 0.0]
  tolerance: 0.1
obstacles:
  - {center: [4.0, 0.3], radius: 0.5}
max_time: 60.0
