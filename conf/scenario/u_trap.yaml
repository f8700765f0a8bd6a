# Section 3.2.3, local minimum in a concave obstacle: a U of three walls
# (3 m wide, 3.5 m deep, walls of radius 0.1), its base between the robot and
# the goal, open away from the goal; the robot starts inside. The pull towards
# the goal holds the robot against the base wall, where eq. 15 (or eq. 12)
# balances it; the side walls keep it on the axis.
# Expected: apf and iapf "stuck" at rest inside the U, on its axis. iapf_mvvo
# detects the local minimum; in MVVO every velocity of the +-60 deg wedge
# around the goal direction leads into a wall, so MV widens the wedge
# (VOConfig.accept_stop = false: standing still does not count as a way out)
# until it finds the opening behind the robot, leaves the U, rounds its
# outside and hands back to IAPF once the goal direction is clear; it reaches
# the goal. vo_mv does the same from the start and reaches it; vo_tg never
# moves (the goal ray is blocked and TG keeps to it). iapf_sa anneals in
# and around the U without reaching the goal (timeout, seeds 0-2).
# (With accept_stop = true, the value before it became a VOConfig field, the
# stop is MV's choice in the wedge: MVVO then holds the robot at rest in the U
# and vo_mv never moves.)
name: u_trap
robot:
  start: [-1.5, 0.0]
  radius: 0.2
  max_speed: 0.5
  max_accel: 1.0
goal:
  position: [4.0, 0.0]
  tolerance: 0.1
walls:
  - {start: [1.0, -1.5], end: [1.0, 1.5], radius: 0.1}    # base, facing the goal
  - {start: [1.0, 1.5], end: [-2.5, 1.5], radius: 0.1}
  - {start: [1.0, -1.5], end: [-2.5, -1.5], radius: 0.1}
max_time: 35.0       # [s] iapf_mvvo reaches the goal at about 30 s
bounds: [-4.0, -3.0, 5.0, 3.0]
