# The hybrids follow the Improved APF with the same gains.
defaults:
  - iapf
  - _self_
