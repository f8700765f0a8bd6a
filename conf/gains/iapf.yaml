# Improved APF gains (section 3.3); the schema and the reason for every
# default are in research/config.py: GainsConfig.
defaults:
  - base_gains

xi: 0.5                  # eq. 14 attraction magnitude
eta: 1.0                 # eq. 15 gain (1 = the paper's form)
attraction: eq14         # the form the paper uses; eq13 for the conic/quadratic one
repulsion_length: 1.0    # [m] eq. 15's decay length (1 m = the paper's form)
repulsion_cutoff: null   # [m] none: the paper's untruncated field
velocity_mode: proportional
velocity_gain: 1.0       # [m/s per field unit]
