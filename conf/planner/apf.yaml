defaults:
  - base_apf

name: apf
