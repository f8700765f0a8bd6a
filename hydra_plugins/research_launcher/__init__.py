"""research's Hydra launcher: a sweep on a pool of local worker processes
that get Hydra's state once each (see process_pool_launcher.py)."""
