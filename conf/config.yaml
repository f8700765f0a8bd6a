# The primary config. `python -m research.run --cfg job` prints it resolved.
defaults:
  - base_config          # the schema (research/config.py: RunConfig)
  - _self_
  - scenario: two_static
  - planner: iapf_mvvo
  - gains: ${planner}    # the gains file named after the planner
  - family: null         # family=NAME draws the scenario from conf/family/NAME.yaml and the seed
  - variant: null        # variant=NAME: one of conf/variant/, a planner and its settings (experiment=ablation)
  - experiment: null     # experiment=NAME picks one of conf/experiment/ (a sweep)

seed: 0                  # the run's np.random.Generator seed (SA is the only stochastic planner)

# the parameters of the per-episode metrics (research/config.py: MetricsConfig; docs/metrics.md)
metrics:
  # [m/s] slower steps are stopped (time_stopped; no heading): below
  # max_accel * dt = 0.05, one step of full acceleration from rest, and ten
  # times the stuck detector's min_step per step (0.002 m/s)
  stopped_speed: 0.02
  # [m] to a moving obstacle's surface: CrowdNav's discomfort_dist (Chen et al. 2019)
  discomfort_distance: 0.2

hydra:
  job:
    chdir: false
  # no .hydra/: Hydra writes it before the run holds its directory's lock, so
  # two runs forced into one directory mixed it; each run records its own
  # job (job.json) once it holds the directory
  output_subdir: null
  # every sweep: a progress line after each job, and the markers and plan
  # that research.aggregate and research.summary read (research/sweep/progress.py)
  callbacks:
    progress:
      _target_: research.sweep.progress.SweepProgress
  # run directories are named after the scene that runs: the family's name
  # when a family draws it (family=crowd), else the scenario's; the time
  # stamp has microseconds, so that runs started in the same second differ
  run:
    dir: runs/single/${now:%Y-%m-%d_%H-%M-%S-%f}_${path_part:${oc.select:family.name,${scenario.name}}}_${path_part:${planner.name}}_s${seed}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d_%H-%M-%S-%f}
    subdir: ${hydra.job.num}_${path_part:${oc.select:family.name,${scenario.name}}}_${path_part:${planner.name}}_s${seed}
