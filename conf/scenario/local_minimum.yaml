# Section 3.2.3, local minimum (Fig. 6): attraction and repulsion collinear,
# opposite and equal, so the robot stops. A concave pair: two discs (r = 1 m)
# side by side across the straight line from start to goal, 0.2 m apart (less
# than the robot's 0.4 m diameter, so the line is blocked). Everything is
# symmetric about y = 0: the pull of eq. 14 (or eq. 10) and the sum of the two
# repulsions of eq. 15 (or eq. 12) lie on that line and cancel in front of the
# pair. The pair is wide enough that this is a true minimum, not a saddle: a
# start off the line (y = 0.6) is pulled back towards y = 0 (for iapf
# dF_y/dy = -0.025 per m at the equilibrium). A single disc, or a pair of
# these discs with centres 2 m apart or closer, gives a saddle instead, which
# holds the robot only while it is exactly on the line.
# Expected: apf stops 0.46 m from the pair's surfaces (eq. 12 is steep) and
# iapf 1.28 m from them (eq. 15 is not), both "stuck" at rest on y = 0;
# iapf_mvvo detects the local minimum, goes around one disc in MVVO, returns
# to IAPF and reaches the goal. vo_mv goes around directly; vo_tg does not
# move (the goal ray is inside the pair's velocity obstacle, so TG's fastest
# admissible speed on it is 0). iapf_sa escapes by a random walk, too slowly
# for max_time (seeds 1 and 2 reach the goal at 70-77 s, seed 0 not in 200 s).
name: local_minimum
robot:
  start: [-3.5, 0.0]
  radius: 0.2
  max_speed: 0.5
  max_accel: 1.0
goal:
  position: [3.0, 0.0]
  tolerance: 0.1
obstacles:
  - {center: [0.0, 1.1], radius: 1.0}
  - {center: [0.0, -1.1], radius: 1.0}
max_time: 30.0       # [s] iapf_mvvo reaches at about 23 s
bounds: [-4.5, -3.5, 4.0, 3.5]
