# IAPF-MVVO+'s field gains: the short-range field Optuna found for the
# paper's hybrid on random_clutter's design seeds 0-9 (conf/gains/iapf_mvvo_tuned.yaml,
# docs/tuning.md). No seed of 100-199, on which docs/ablation.md reports, was
# used to choose them.
defaults:
  - iapf
  - _self_

eta: 0.5000922936018009          # the repulsion only just outweighs xi at contact
repulsion_length: 0.3700934525966647   # [m] a short-range field: discs push only when near
velocity_gain: 2.96749511445056  # [m/s per field unit] the force map of speed_rule=force
