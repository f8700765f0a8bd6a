# The gain-tuning app (research/tune.py). One job = one Optuna trial = one
# gains setting, run on every training seed of the family; it returns the
# mean cost, which the sweeper minimises. After the sweep the TuningReport
# callback sets the default and the best gains against each other on the
# held-out seeds (tuning_report.md / .json in the sweep dir).
#   python -m research.tune -m experiment=tune_iapf_mvvo    # a sweep and its report
#   python -m research.tune                                 # the gains below on the train seeds
#   python -m research.tune --cfg job                       # the composed config
defaults:
  - base_tune_config     # the schema (research/tune.py: TuneRunConfig)
  - _self_
  - scenario: two_static # required by the schema, unused: the family draws each scene
  - planner: iapf_mvvo
  - gains: ${planner}    # the defaults the search starts from and the report compares with
  - family: random_clutter
  - experiment: null     # experiment=tune_<planner> (conf/experiment/)
  - override hydra/sweeper: optuna

tune:
  train_seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  test_seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109,
               110, 111, 112, 113, 114, 115, 116, 117, 118, 119]
  failure_cost: 10.0     # above any reached episode's time ratio (research/tune.py: TuneConfig)

log:
  # A sweep runs hundreds of episodes; metrics.json per episode is enough to
  # inspect a trial. log.enabled=true writes every episode.rrd too.
  enabled: false

hydra:
  job:
    chdir: false
  run:
    dir: runs/single/${now:%Y-%m-%d_%H-%M-%S}_tune_${oc.select:family.name,none}_${planner.name}
  sweep:
    dir: runs/tune/${planner.name}/${oc.select:family.name,none}
    subdir: ${hydra.job.num}
  sweeper:
    direction: minimize
    sampler:
      seed: 0            # TPE's own generator: the same command gives the same trials
    n_trials: 30
    n_jobs: 1            # trials asked per batch; 1 lets every trial learn from all before it
  hydra_logging:
    loggers:
      alembic:           # imported by Optuna; its INFO lines say nothing about the sweep
        level: WARNING
  callbacks:
    tuning_report:
      _target_: research.tune.TuningReport
