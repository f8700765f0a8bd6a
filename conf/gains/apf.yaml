# Traditional APF gains (section 3.2, eq. 10-12).
defaults:
  - base_gains

xi: 0.1                  # [field units per m] eq. 10: the pull grows with the distance to the goal
eta: 0.05                # eq. 12 repulsion gain
d_max: 1.0               # [m] eq. 11-12 influence distance of each obstacle
velocity_mode: proportional
velocity_gain: 1.0       # [m/s per field unit]
