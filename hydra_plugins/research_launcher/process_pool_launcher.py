"""A Hydra launcher that runs a sweep's jobs on a pool of forked local
worker processes (``hydra/launcher=process_pool``; ``local`` in conf/).

Why not Hydra's joblib launcher (``hydra/launcher=joblib``, still
installed): joblib pickles a job's arguments for every job, and those are
the whole of Hydra's state (the config loader with its repository, the
sweep's config, the config store's every schema): 0.16 s a job for jobs of
0.1-0.2 s, so two joblib workers are hardly faster than one. Here each
worker is forked from the launching process and has that state from its
start; a job travels as its number and override strings and comes back as
Hydra's ``JobReturn`` (``_core``).

The workers are started at the launcher's setup, so their warm-up (rerun's
import, numba's cached kernels: ``warm_up``) runs while the sweeper checks
the sweep's configs. Each worker runs its own run of consecutive jobs
(taking half of another's when its own is done) and composes their configs,
in parallel, with Hydra's ``load_sweep_config``, or copies its previous
job's config where the two differ only in plain values such as a grid's
seed (``reuse_composition``, ``_core.Composer``); it runs them with Hydra's
``run_job``, as the joblib launcher does: job directories, ``.hydra/``
files, logging and callbacks are Hydra's. Results come back in the order of
the jobs. A job that raises is a failed ``JobReturn``, as in every Hydra
launcher; a worker that dies (killed, out of memory) stops the sweep with an
error naming the jobs that did not finish. Ctrl-C interrupts the running
jobs (their cleanup runs, as in a plain run) and stops every worker; a
worker also dies with the launching process, SIGKILL included.
"""

from __future__ import annotations

import weakref
from pathlib import Path
from typing import Optional, Sequence

from hydra.core.utils import JobReturn
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig


class ProcessPoolLauncher(Launcher):
    def __init__(self, n_jobs: int = -1, warm_up: Optional[str] = None, jobs_per_worker: Optional[int] = 200,
                 reuse_composition: bool = True) -> None:
        from ._core import platform_has_fork, worker_count

        worker_count(n_jobs, 1)  # refuses a bad n_jobs now
        if jobs_per_worker is not None and (isinstance(jobs_per_worker, bool) or not isinstance(jobs_per_worker, int)
                                            or jobs_per_worker < 1):
            raise ValueError(f"hydra.launcher.jobs_per_worker must be a positive number of jobs or null, "
                             f"got {jobs_per_worker!r}")
        if not platform_has_fork():
            raise RuntimeError("hydra/launcher=process_pool forks its workers, which this platform cannot: "
                               "use hydra/launcher=joblib")
        self.n_jobs = n_jobs
        self.warm_up = warm_up
        self.jobs_per_worker = jobs_per_worker
        self.reuse_composition = reuse_composition
        self.config: Optional[DictConfig] = None
        self.pool = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        """Keep Hydra's state and start the workers (one per core or per
        job, whichever is fewer), which warm up while the sweeper checks the
        sweep's configs."""
        import sys

        from research.sweep.grid import sweep_size

        from ._core import worker_count

        self.config = config
        self.state = (hydra_context, config, task_function)
        self.workers = worker_count(self.n_jobs, sweep_size(config) or sys.maxsize)
        if self.pool is None:
            self._start()

    def _start(self) -> None:
        from ._core import Pool

        self.pool = Pool(self.state, self.workers, self.warm_up, self.jobs_per_worker, self.reuse_composition)
        weakref.finalize(self, self.pool.stop)

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        from hydra.core.utils import configure_log, filter_overrides, setup_globals

        from ._core import log

        assert self.config is not None
        setup_globals()
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        log.info(f"Launching {len(job_overrides)} jobs on {self.workers} worker processes, "
                 f"sweep output dir : {sweep_dir}")
        for idx, overrides in enumerate(job_overrides):
            log.info("\t#{} : {}".format(initial_job_idx + idx, " ".join(filter_overrides(overrides))))
        if self.pool is None:  # stopped by an earlier batch's failure
            self._start()
        try:
            return self.pool.run(job_overrides, initial_job_idx)
        except BaseException:
            self.pool = None  # stopped by run
            raise
