# Section 3.2.3, a special local minimum that Simulated Annealing does not
# solve: "the robot cannot pass between closely placed obstacles (a narrow
# corridor)". A barrier (x = 0, from |y| = 0.4 to 6 m) with a corridor 2 m
# long through it: walls at y = +-0.4 of radius 0.1, so the free width is
# 0.6 m, 1.5 robot diameters. The straight line from start to goal runs down
# the corridor's axis. At the mouth the ends of four walls (the two barrier
# halves and the two corridor walls, each one obstacle for eq. 15) push the
# robot back, so the Improved APF stops 2.3 m before the mouth; inside the
# corridor the two side walls would cancel and let it through, but it never
# gets there. "Narrow" is relative to eq. 15's 1 m decay length, not to the
# robot: the same layout still traps iapf with a 2.2 m wide corridor and lets
# it through from 3 m.
# Expected: apf and iapf "stuck" in front of the mouth, on the axis. iapf_sa
# does not get through (timeout, seeds 0-2): |F_avg| over the bounds is 0.55,
# above the pull xi = 0.5 that |F| tends to in the open, so eq. 17's cost
# keeps falling as the annealing walk moves away from the barrier and never
# gets below epsilon = 0.05 near it; the walk drifts away (to x = -9 m for
# seed 0) and never enters the corridor, whose usable strip (where the
# robot's centre fits) is 0.2 m wide. vo_tg and vo_mv go straight down the
# corridor and reach the goal (0.10 m clearance each side). iapf_mvvo reaches
# the goal but NOT through the corridor: its first MVVO leg heads for the
# mouth, the hysteresis (1 s, 0.5 m) hands back to IAPF 1.95 m outside it,
# and IAPF pushes it back; the second MVVO leg runs along the barrier and
# round its end at y = -6 m.
name: narrow_corridor
robot:
  start: [-3.0, 0.0]
  radius: 0.2
  max_speed: 0.5
  max_accel: 1.0
goal:
  position: [4.0, 0.0]
  tolerance: 0.1
walls:
  - {start: [0.0, 0.4], end: [0.0, 6.0], radius: 0.1}
  - {start: [0.0, -0.4], end: [0.0, -6.0], radius: 0.1}
  - {start: [0.0, 0.4], end: [2.0, 0.4], radius: 0.1}
  - {start: [0.0, -0.4], end: [2.0, -0.4], radius: 0.1}
max_time: 45.0       # [s] iapf_mvvo's detour takes about 40 s
bounds: [-4.0, -7.0, 5.0, 7.0]
