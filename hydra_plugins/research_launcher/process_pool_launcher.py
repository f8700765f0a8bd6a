"""A Hydra launcher that runs a sweep's jobs on a pool of local processes.

Why not Hydra's joblib launcher (``hydra/launcher=joblib``, still
installed): joblib pickles a job's arguments for every job, and the
arguments of a Hydra job are the whole of Hydra's state (the config loader
with its repository, the sweep's config, the config store's every schema).
Measured on the bench's 40-job sweep with two workers: 16.7 s of CPU through
joblib against 10.2 s through this pool, 0.16 s a job (pickling and
unpickling) against jobs of 0.1-0.2 s; two joblib workers finished it no
faster than one (docs/performance.md).

Here each worker receives that state once, when it starts:

- with the ``fork`` start method (the default where the platform has it)
  the launcher's setup forks one copy of the launching process, state and
  imports included, which runs the warm-up and then forks every worker
  (``_warm_fork``): nothing is pickled, and the warm-up runs once per sweep;
- with ``forkserver`` or ``spawn`` the state is pickled once per worker
  (by cloudpickle, as joblib does, since Hydra's task function is not
  importable by name).

A job then travels as its number and its override strings (and the merge of
its config groups when research/sweep/compose.py made it in the launching
process: the workers start before the sweeper's check makes it), and comes
back as Hydra's ``JobReturn``. Everything a job does in between is
Hydra's: the same ``load_sweep_config`` and ``run_job`` as the joblib
launcher's ``execute_job``, so job directories, ``.hydra/`` files, logging
and callbacks are the same. Results come back in the order of the jobs. A
job that raises is a failed ``JobReturn``, as in every Hydra launcher; a
worker that dies (killed, out of memory) stops the sweep with an error
naming the jobs that did not finish. Ctrl-C cancels the jobs not started and
interrupts the running ones (idle workers ignore it; see ``_core.stop_workers``).
After ``jobs_per_worker`` jobs per worker, the pool is replaced by fresh
workers (the jobs in flight finish first): memory a worker keeps from job to
job is bounded, whatever keeps it (rerun 0.41 keeps two threads and about
1.3 MB per log written). With one worker (``n_jobs`` 1, or a 1-core
machine) the jobs run in the launching process, warmed up as a worker is,
when the sweep has at most ``jobs_per_worker`` of them, otherwise on one
worker process, replaced as
the others (as when the sweep's size cannot be told from its config).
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
    def __init__(self, n_jobs: int = -1, start_method: Optional[str] = None, warm_up: Optional[str] = None,
                 jobs_per_worker: Optional[int] = 200) -> None:
        from ._core import start_method as resolve

        if jobs_per_worker is not None and (isinstance(jobs_per_worker, bool) or not isinstance(jobs_per_worker, int)
                                            or jobs_per_worker < 1):
            raise ValueError(f"hydra.launcher.jobs_per_worker must be a positive number of jobs or null, "
                             f"got {jobs_per_worker!r}")
        self.n_jobs = n_jobs
        self.start_method = resolve(start_method)
        self.warm_up = warm_up
        self.jobs_per_worker = jobs_per_worker
        self.jobs_on_pool = 0  # jobs the current pool has been given
        self.in_process = False  # the jobs run in the launching process (setup decides)
        self.config: Optional[DictConfig] = None
        self.task_function: Optional[TaskFunction] = None
        self.hydra_context: Optional[HydraContext] = None
        self.pool = None
        self.server = None  # the warm fork server (start_method fork)

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        """Keep Hydra's state and, unless the jobs run in this process, start
        what warms up while the sweeper checks the sweep's configs: the fork
        server (``fork``), or the workers themselves."""
        import sys

        from ._core import worker_count

        self.config = config
        self.task_function = task_function
        self.hydra_context = hydra_context
        size = _sweep_size(config)
        self.workers = worker_count(self.n_jobs, size or sys.maxsize)
        # one worker: in this process when the sweep is known to fit one
        # worker's jobs_per_worker; otherwise on a worker process, started from
        # here (never forked after jobs ran here: a fork must not copy
        # rerun's threads; the fork server is forked before any job)
        self.in_process = self.workers == 1 and size is not None and (
            self.jobs_per_worker is None or size <= self.jobs_per_worker)
        if self.in_process or self.pool is not None:
            return
        if self.start_method == "fork":
            # the warm server now; the workers, forked from it, at the first
            # launch (forking one waits for the server's warm-up)
            from ._core import start_server

            if self.server is None:
                self.server = start_server(self._state(), self.warm_up)
                weakref.finalize(self, self.server.stop)
        else:
            self._start()

    def _start(self) -> None:
        from ._core import start_pool

        self.pool = start_pool(self._state(), self.start_method, self.workers, self.warm_up, self.server)
        self.jobs_on_pool = 0
        weakref.finalize(self, self.pool.shutdown, wait=True, cancel_futures=True)

    def _state(self):
        state = (self.hydra_context, self.config, self.task_function)
        if self.start_method == "fork":
            return state  # a forked worker has it in its memory
        from hydra.core.singleton import Singleton

        from ._core import cloudpickle

        return cloudpickle().dumps((*state, Singleton.get_state()))

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        from hydra.core.utils import configure_log, filter_overrides, setup_globals

        from ._core import execute_job, log, run_jobs, set_state, shared_merge, warm_up_and_freeze

        assert self.config is not None and self.task_function is not None and self.hydra_context is not None
        setup_globals()
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        if self.in_process:
            how = "in this process"
        else:
            how = f"on {min(self.workers, len(job_overrides))} worker processes ({self.start_method})"
        log.info(f"Launching {len(job_overrides)} jobs {how}, sweep output dir : {sweep_dir}")
        for idx, overrides in enumerate(job_overrides):
            log.info("\t#{} : {}".format(initial_job_idx + idx, " ".join(filter_overrides(overrides))))

        if self.in_process:
            set_state((self.hydra_context, self.config, self.task_function))
            # as a worker starts: the warm-up's imports frozen out of the
            # collector's scans (loaded by the first job instead, they were
            # scanned in every job: 0.14-0.17 s a job against 0.12-0.13)
            warm_up_and_freeze(self.warm_up)
            return [execute_job(initial_job_idx + i, o) for i, o in enumerate(job_overrides)]
        results: list[JobReturn] = []
        done = 0
        while done < len(job_overrides):
            if self.pool is None:  # the first batch after a recycle, or after a broken pool
                self._start()
            room = len(job_overrides) - done
            if self.jobs_per_worker is not None:
                room = min(room, self.jobs_per_worker * self.workers - self.jobs_on_pool)
            if room <= 0:  # recycle: fresh workers, whatever the old ones kept
                self.pool.shutdown(wait=True)
                self.pool = None
                continue
            chunk = job_overrides[done:done + room]
            shared = [shared_merge(self.hydra_context, self.config, o) for o in chunk]
            try:
                results += run_jobs(self.pool, chunk, initial_job_idx + done, shared)
            except BaseException:
                self.pool = None  # stopped by run_jobs; a later batch starts a new one
                raise
            self.jobs_on_pool += len(chunk)
            done += len(chunk)
        return results


def _sweep_size(config: DictConfig) -> Optional[int]:
    """The jobs the sweep will launch, when it can be told from its config
    (research.sweep.progress.sweep_size: the basic sweeper's grid, Optuna's
    n_trials), so a sweep of fewer jobs than cores starts fewer workers."""
    try:
        from research.sweep.progress import sweep_size
    except ImportError:
        return None
    return sweep_size(config)

