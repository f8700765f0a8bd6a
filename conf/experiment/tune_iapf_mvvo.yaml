# @package _global_
# Tune IAPF-MVVO's potential-field gains on random_clutter with Optuna's TPE,
# then compare default and tuned gains on the held-out seeds.
#   python -m research.tune -m experiment=tune_iapf_mvvo [hydra.sweeper.n_trials=N]
# Trials land in runs/tune/iapf_mvvo/random_clutter/<n>/, the report in
# runs/tune/iapf_mvvo/random_clutter/tuning_report.{md,json}.
#
# random_clutter because there the gains decide: with the defaults IAPF-MVVO
# times out on 2 of seeds 0-19 and 7 of seeds 100-119, after 26-36 m of path
# for 8-11 m of straight line, switching between IAPF and MVVO; IAPF's field
# is what holds it (IAPF alone is stuck on 14 of seeds 0-19, and
# repulsion_length = 0.3 m alone takes it to 19/20). On the other families
# IAPF-MVVO already reaches all of seeds 0-19 with the defaults.
#
# The seeds (tune.train_seeds 0-9, tune.test_seeds 100-119) and the failure
# cost are conf/tune.yaml's: this file also composes under conf/config.yaml
# (tests/test_config.py composes every experiment there), whose schema has
# no tune node.
#
# Search space. The command is clip(velocity_gain * (F_att + F_rep)) with
# |F_att| = xi (eq. 14) and F_rep = eta * sum exp(-d / repulsion_length)
# (eq. 15), so it depends on the gains only through velocity_gain * xi,
# eta / xi and repulsion_length: xi stays at 0.5 (the field's unit) and
# searching it too would add a direction along which nothing changes.
defaults:
  - override /planner: iapf_mvvo
  - override /family: random_clutter
  - override /hydra/sweeper: optuna

hydra:
  sweeper:
    sampler:
      seed: 0
    n_trials: 30         # 10 random start-up trials of TPE, then 20 guided ones
    n_jobs: 1
    params:
      # Head-on, eq. 14 and 15 balance at d = repulsion_length * ln(eta / xi):
      # eta = 0.5 = xi at contact, eta = 5 at 2.3 repulsion lengths. A ratio,
      # so searched on a log scale. Default 1.0 (the paper's form).
      gains.eta: tag(log, interval(0.5, 5.0))
      # [m] 0.2 m is the robot radius, about the narrowest gap the clutter
      # leaves open; 2 m is a fifth of the 10 m box, where every disc in the
      # room pushes. Default 1.0 (the paper's bare exponent).
      gains.repulsion_length: interval(0.2, 2.0)
      # [m/s per field unit] 1 (the default) cruises at max_speed only with no
      # repulsion at all; 4 keeps full speed until the repulsion cancels 3/4
      # of the attraction. Below 1 the robot never reaches max_speed.
      gains.velocity_gain: interval(1.0, 4.0)
  callbacks:
    tuning_report:       # conf/tune.yaml has it too; here it refuses to run under research.run
      _target_: research.tune.TuningReport
