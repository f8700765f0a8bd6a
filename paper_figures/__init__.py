"""The paper's figures, drawn from the run logs only.

``python -m paper_figures [--runs runs] [--out runs/figures]`` regenerates
every figure as PNG and PDF. Each module draws one figure or one group of
figures, ``make(runs: sources.Runs) -> list[Made | Skipped]``, and reads the
.rrd logs through ``research.log.reader`` (via ``paper_figures.sources``); none
imports a planner or runs a simulation (tests/paper_figures/test_figures.py checks the
imports of every module here).

| module                    | figures | logs read |
|---------------------------|---------|-----------|
| fig01_03_velocity_space   | 1, 2, 3 | paper_5_1/iapf_mvvo (first "-> mvvo" step) |
| fig04_forces              | 4       | paper_5_1/iapf |
| fig05_07_problems         | 5, 6, 7 | gallery/{gravity_imbalance,local_minimum,oscillation}/{apf,iapf} |
| fig09_11_trajectories     | 9, 11   | paper_5_1, paper_5_2: iapf, iapf_sa, iapf_mvvo, every seed |
| fig10_12_bars             | 10, 12  | the same |
| gallery_overview          | (extra) | gallery/*/* |

Every PNG carries a stamp (``stamp``): the commit and a digest of the code
that drew it, and the digest of each log it read. ``python -m paper_figures
--check [docs/figures]`` (``freshness``) redraws every figure and compares
its pixels with the committed copy: fresh, stale (and, from the stamps,
whether other code or other logs drew it), missing; ``--update DIR``
refreshes the stale copies.
"""
