# @package _global_
# The ablation of IAPF-MVVO+ (docs/ablation.md): the paper's hybrid, the new
# planner, the new planner with each rule switched off alone, and the
# baselines, on every procedural family, on the held-out seeds 100-199 (the
# rules and their defaults were designed on seeds 0-99 only).
#   python -m research.run -m experiment=ablation
#   python -m research.ablation runs/ablation     # the table of docs/ablation.md
# The paper's scenarios: experiment=ablation_scenarios. Runs land in
# runs/ablation/<family>/<variant>/seed_<seed>/. Fewer: variant=paper,plus
# seed='range(100,120)'. A family setting reaches every family of the sweep
# (family.speed_max=0.3); a harder crowd: family=circle_crossing family.n_agents=8.
defaults:
  - override /hydra/launcher: local
  - override /hydra/sweeper: grid
  # the family the sweep composes with (each job sets its own), so that an
  # override family.KEY=VALUE reaches every family of the sweep
  - override /family: random_clutter

hydra:
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, overwrite, family, variant, seed]
  sweep:
    dir: runs/ablation
    subdir: ${family.name}/${hydra:runtime.choices.variant}/seed_${seed}${run_tag:${hydra.job.override_dirname}}
  sweeper:
    params:
      family: random_clutter,crossing,crowd,traps,corridor,passing_disc,symmetric_trap,circle_crossing,antipodal
      variant: paper,plus,no_goal_truncation,no_moving_horizon,no_moving_margin,no_speed_rule,no_progress,no_backoff,no_evade,safety_1s,paper_gains,vo_mv,orca,dwa
      seed: range(100,200)
