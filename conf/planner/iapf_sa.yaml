# IAPF with Simulated Annealing escape (section 3.4).
defaults:
  - base_iapf_sa

name: iapf_sa
