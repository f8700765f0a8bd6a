defaults:
  - base_iapf

name: iapf
