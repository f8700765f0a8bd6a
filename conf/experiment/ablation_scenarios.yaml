# @package _global_
# The ablation of IAPF-MVVO+ on the paper's hand-made scenarios
# (conf/scenario/), one run each (every planner here is deterministic):
#   python -m research.run -m experiment=ablation_scenarios
#   python -m research.ablation runs/ablation_scenarios
defaults:
  - override /hydra/launcher: local
  - override /hydra/sweeper: grid

hydra:
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, overwrite, scenario, variant, seed]
  sweep:
    dir: runs/ablation_scenarios
    subdir: ${scenario.name}/${hydra:runtime.choices.variant}/seed_${seed}${run_tag:${hydra.job.override_dirname}}
  sweeper:
    params:
      scenario: two_static,static_and_moving,local_minimum,u_trap,oscillation,narrow_corridor,goal_near_obstacle,gravity_imbalance
      variant: paper,plus,no_goal_truncation,no_moving_horizon,no_moving_margin,no_speed_rule,no_progress,no_backoff,no_evade,safety_1s,paper_gains,vo_mv,orca,dwa
      seed: "0"
