# Dynamic Window Approach, holonomic variant (Fox, Burgard, Thrun 1997): a
# baseline; DWAConfig holds its parameters and the reason for each default.
defaults:
  - base_dwa

name: dwa
