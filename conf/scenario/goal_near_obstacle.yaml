# Section 3.2.3, a special local minimum that Simulated Annealing does not
# solve: "if the goal is very close to an obstacle, the robot may not be able
# to reach it" (goals non-reachable with obstacles nearby). The goal is 0.3 m
# from the surface of a disc, so the robot standing on it clears the disc by
# 0.1 m. The straight line from the start, coming in at 60 deg to the disc's
# radius through the goal, is free (its least clearance, 0.1 m, is at the
# goal). Near the goal the pull is still xi (eq. 14) or small (eq. 10) while
# the disc pushes harder: eq. 15 balances eq. 14 where exp(-d) = 0.5,
# d = 0.69 m, which is 0.6 m beyond the goal on the disc's radius through it.
# Expected: iapf "stuck" at rest there, 0.6 m from the goal; apf "stuck"
# about 0.6 m from the goal, still creeping (< 2 cm/s) towards its own
# balance point.
# iapf_mvvo reaches: at the IAPF rest point the goal direction points at the
# disc (inside its velocity obstacle), so MVVO takes over and hands back to
# IAPF only once the robot is 0.5 m closer to the goal than where it was
# trapped (HybridConfig.leave_distance), past the trap. iapf_sa wanders: most
# seeds time out, some find the goal
# (the paper's SA limitation). vo_mv reaches the goal on the straight line; vo_tg never moves
# (the goal ray runs on into the disc, so it is inside the untruncated
# velocity obstacle and TG's fastest admissible speed on it is 0).
name: goal_near_obstacle
robot:
  start: [2.8, 3.5]
  radius: 0.2
  max_speed: 0.5
  max_accel: 1.0
goal:
  position: [0.8, 0.0]
  tolerance: 0.1
obstacles:
  - {center: [0.0, 0.0], radius: 0.5}
max_time: 50.0       # [s] apf creeps to its rest point: "stuck" only at about 38 s
bounds: [-1.5, -2.0, 4.0, 4.5]
