# Paper 5.1, two static obstacles: a layout that traps the Improved APF.
# Two discs side by side across the straight line from start to goal; inflated
# by the robot radius they overlap, so the line is blocked and the symmetric
# pull of eq. 14 against the two repulsions of eq. 15 has an equilibrium in
# front of the pair (the local minimum of Fig. 6). (The layout of a common
# course exercise, scaled by 2.)
# Expected: iapf stops there (stuck); iapf_sa and iapf_mvvo reach the goal,
# iapf_mvvo faster and on a shorter path, passing closer to an obstacle.
name: two_static
robot:
  start: [-3.0, -3.0]
  radius: 0.2
  max_speed: 0.5
  max_accel: 1.0
goal:
  position: [3.0, 3.0]
  tolerance: 0.1
obstacles:
  - {center: [1.0, 0.0], radius: 0.6}
  - {center: [0.0, 1.0], radius: 0.6}
max_time: 150.0      # [s] long enough for IAPF-SA, which escapes by a random walk
bounds: [-4.0, -4.0, 4.0, 4.0]
