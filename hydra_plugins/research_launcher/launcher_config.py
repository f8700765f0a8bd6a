"""``hydra/launcher=process_pool``: the launcher's config schema (Hydra
imports every module of hydra_plugins at start-up; this one is light)."""

from dataclasses import dataclass
from typing import Optional

from hydra.core.config_store import ConfigStore


@dataclass
class ProcessPoolLauncherConf:
    _target_: str = "hydra_plugins.research_launcher.process_pool_launcher.ProcessPoolLauncher"
    # Worker processes [count]. -1: one per core this process may run on
    # (its CPU affinity); never more than the batch has jobs. 1 runs the
    # jobs one after another in the launching process (no worker at all)
    # when the sweep has at most jobs_per_worker jobs; a longer sweep (or one
    # of unknown size) runs on one worker process, replaced as below.
    n_jobs: int = -1
    # How workers start: null picks "fork" where the platform has it and
    # "spawn" elsewhere. "fork": the launcher's setup forks one copy of the
    # launching process, which runs warm_up and then forks every worker (no
    # second import of Hydra, numpy, research, no pickled state, one warm-up
    # per sweep). "forkserver" and "spawn" send Hydra's state to each worker
    # once, pickled, and each worker runs warm_up.
    start_method: Optional[str] = None
    # A function of no arguments (dotted path) run before the first job, e.g.
    # to import what every job needs; null: none. It runs from the
    # launcher's setup on (in the fork server, or in each forkserver/spawn
    # worker), so it overlaps the sweeper's check of the sweep's configs. A
    # warm-up that raises is logged, not fatal.
    warm_up: Optional[str] = None
    # Jobs per worker before the pool is replaced by fresh workers [count];
    # null: never. Bounds what a worker keeps from job to job: rerun 0.41
    # keeps two threads and about 1.3 MB per log written, 0.3 GB per 200
    # logged jobs. A replacement waits for the jobs in flight; with "fork"
    # the new workers are forked warm, with the others they warm up again
    # (about 1 s).
    jobs_per_worker: Optional[int] = 200


ConfigStore.instance().store(
    group="hydra/launcher", name="process_pool", node=ProcessPoolLauncherConf, provider="research_launcher",
)
