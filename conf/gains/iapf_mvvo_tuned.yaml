# IAPF-MVVO's gains as tuned by Optuna on random_clutter (docs/tuning.md):
#   python -m research.tune -m experiment=tune_iapf_mvvo
# -> runs/tune/iapf_mvvo/random_clutter/optimization_results.yaml (best_params,
# 30 TPE trials, sampler seed 0, train seeds 0-9). Use with
#   python -m research.run planner=iapf_mvvo gains=iapf_mvvo_tuned
# How they carry over to the other families: docs/benchmark.md.
defaults:
  - iapf
  - _self_

eta: 0.5000922936018009          # the search's lower bound: the repulsion only just outweighs xi at contact
repulsion_length: 0.3700934525966647   # [m] a short-range field: discs push only when near
velocity_gain: 2.96749511445056  # [m/s per field unit] full speed until the repulsion cancels 2/3 of the attraction
