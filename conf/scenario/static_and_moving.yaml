# Paper 5.2, two static obstacles and one moving obstacle. The Improved APF
# is not trapped here: it reaches the goal. But around t = 9 s the repulsion
# of the first static disc and of the large disc coming down across the
# straight line add up against the pull, and IAPF crawls (0.07 m in 2 s), so
# both hybrids classify it as stuck and engage SA / MVVO.
# Expected: all three reach the goal; iapf_sa has the longest path and is the
# slowest; iapf and iapf_mvvo are similar.
name: static_and_moving
robot:
  start: [-4.0, 0.0]
  radius: 0.2
  max_speed: 0.5
  max_accel: 1.0
goal:
  position: [4.0, 0.0]
  tolerance: 0.1
obstacles:
  - {center: [-2.0, 1.8], radius: 0.6}
  - {center: [-0.5, -1.8], radius: 0.6}
  - {center: [0.5, 3.0], radius: 0.8, velocity: [0.0, -0.3]}   # crosses y = 0 at t = 10 s
max_time: 150.0
bounds: [-5.0, -4.0, 5.0, 4.0]
