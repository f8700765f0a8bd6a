# @package _global_
# The paper's claims of 5.1 and 5.2 as rates over drawn layouts: iapf, iapf_sa
# and iapf_mvvo on 50 layouts of each of the two families drawn after the
# paper's layouts (symmetric_trap: 5.1's two-disc trap; passing_disc: 5.2's
# two static discs and a crossing one), then the claims tested on each layout.
#   python -m research.run -m experiment=paper_claims
#   python -m research.claims runs/paper_claims --hand runs/paper_5_1 runs/paper_5_2
# Runs land in runs/paper_claims/<family>/<planner>/seed_<seed>/. The seed
# draws the layout and SA's walk. Smaller: seed='range(0,5)'.
defaults:
  - override /hydra/launcher: local
  - override /hydra/sweeper: grid  # checks one job per new value up front, not every job
  # the family the sweep composes with (each job sets its own), so that an
  # override family.KEY=VALUE reaches every family of the sweep
  - override /family: symmetric_trap

hydra:
  job:
    config:
      override_dirname:
        # what the subdir names already; any other override gets a path part of its own
        exclude_keys: [experiment, overwrite, family, planner, seed]
  sweep:
    dir: runs/paper_claims
    subdir: ${family.name}/${planner.name}/seed_${seed}${run_tag:${hydra.job.override_dirname}}
  sweeper:
    params:
      family: symmetric_trap,passing_disc
      planner: iapf,iapf_sa,iapf_mvvo
      seed: range(0,50)
