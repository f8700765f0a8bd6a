"""research's Hydra sweeper: Hydra's grid sweep, its up-front check on a
covering subset of the jobs (see grid_sweeper.py)."""
