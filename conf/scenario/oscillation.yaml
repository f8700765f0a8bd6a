# Section 3.2.3, local oscillation (Fig. 7): attraction and repulsion stay
# parallel (everything lies on y = 0) but their magnitudes are not equal from
# one step to the next, so the robot is pushed back and forth. One disc
# straight between start and goal; the goal is far (33 m), which is what
# eq. 10 needs: its pull 0.1 * 31 m = 3.1 is balanced by eq. 12 only 0.23 m
# from the surface, where eq. 12 is so steep (d|F|/dd = 45 per m) that one
# control step (0.05 s) overshoots the balance: the step map has slope
# 1 - 45 * 0.05 = -1.3, below -1. (With the goal at 25 m apf chatters for a
# few seconds, then settles.) The robot brakes hard (3 m/s^2) so that the
# acceleration limit does not smooth the reversals away.
# Expected with the default gains: apf chatters in front of the disc (about
# one reversal per control step, amplitude 4 mm) until the loop ends the
# episode as "stuck" (no progress for sim.stuck_window). iapf does not oscillate: with the default
# "proportional" velocity mode it settles at rest 0.69 m from the surface
# (the paper: oscillation "can be traced back to" the local minimum with
# suitable constants), so both hybrids report a "local_minimum" there.
# The oscillation of the Improved APF needs gains.velocity_mode=unit (speed
# always max_speed along F), which is not a scenario field:
#   python -m research.run scenario=oscillation planner=iapf gains.velocity_mode=unit
# iapf then bangs back and forth across the balance point (amplitude 9 cm,
# about 3 reversals per second) and ends "stuck"; with the same override
# iapf_mvvo and iapf_sa report "oscillation" (not "local_minimum") as the
# reason of their first mode switch, and iapf_mvvo reaches the goal.
# vo_tg never moves (the goal ray is inside the disc's velocity obstacle);
# vo_mv goes round the disc and reaches the goal.
name: oscillation
robot:
  start: [-3.0, 0.0]
  radius: 0.2
  max_speed: 0.5
  max_accel: 3.0
goal:
  position: [30.0, 0.0]
  tolerance: 0.1
obstacles:
  - {center: [0.0, 0.0], radius: 0.5}
max_time: 75.0       # [s] iapf_mvvo and vo_mv need 66-71 s for the 33 m
bounds: [-4.0, -2.0, 31.0, 2.0]
