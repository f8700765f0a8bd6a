"""``hydra/launcher=process_pool``: the launcher's config schema (Hydra
imports every module of hydra_plugins at start-up; this one is light)."""

from dataclasses import dataclass
from typing import Optional

from hydra.core.config_store import ConfigStore


@dataclass
class ProcessPoolLauncherConf:
    _target_: str = "hydra_plugins.research_launcher.process_pool_launcher.ProcessPoolLauncher"
    # Worker processes [count], forked from the launching process at the
    # launcher's setup. -1: one per core this process may run on (its CPU
    # affinity); never more than the sweep has jobs.
    n_jobs: int = -1
    # A function of no arguments (dotted path) each worker runs as it
    # starts, e.g. to import what every job needs; null: none. It overlaps
    # the sweeper's check of the sweep's configs. One that raises is logged,
    # not fatal.
    warm_up: Optional[str] = None
    # Jobs a worker runs before a fresh worker replaces it [count]; null:
    # never. Bounds what a worker keeps from job to job: rerun 0.41 keeps two
    # threads and about 1.3 MB per log written. The replacement is forked
    # while the other workers go on, and warms up again (about 1 s).
    jobs_per_worker: Optional[int] = 200
    # A job that differs from one its worker composed earlier only in plain
    # config values excluded from hydra.job.override_dirname (a grid's seed)
    # gets a copy of that config with the values set instead of a fresh
    # composition by Hydra: the same config for a twentieth of the cost
    # (_core.Composer says when it applies). false: Hydra composes every job.
    reuse_composition: bool = True


ConfigStore.instance().store(
    group="hydra/launcher", name="process_pool", node=ProcessPoolLauncherConf, provider="research_launcher",
)
