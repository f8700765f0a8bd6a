# IAPF-MVVO (section 4): IAPF, switching to MV Velocity Obstacles when stuck.
defaults:
  - base_iapf_mvvo

name: iapf_mvvo
