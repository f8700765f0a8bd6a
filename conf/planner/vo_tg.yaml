# Pure Velocity Obstacle planner (section 2.3); VOConfig holds its parameters.
defaults:
  - base_vo

name: vo_tg
