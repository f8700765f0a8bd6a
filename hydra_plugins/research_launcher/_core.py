"""The launcher's work, in a module Hydra's plugin scan leaves alone.

Hydra's plugin scan executes every module of hydra_plugins whose name does
not start with an underscore, again if it was imported already; in a worker
started by forkserver or spawn that would reset the worker's state kept
here (the reason hydra_joblib_launcher keeps its work in ``_core`` too).
"""

from __future__ import annotations

import logging
import os
import pickle
import signal
from typing import Any, Optional, Sequence

from hydra.core.utils import JobReturn

log = logging.getLogger(__name__)

START_METHODS = ("fork", "forkserver", "spawn")

# in a worker: (hydra_context, config, task_function), set once when it starts
_STATE: Optional[tuple] = None
# True in a worker that got its state pickled: it sends results pickled by
# cloudpickle too (a job's config holds Hydra's schema dataclasses, which
# Hydra's plugin scan may have imported a second time in such a worker)
_PICKLED = False
# True in a pool worker (not in the launching process running jobs itself)
_IN_WORKER = False
_FROZEN = False  # freeze_imports done


def cloudpickle():
    """The cloudpickle module: the package itself where it is installed
    (joblib >= 1.6 depends on it and no longer vendors a copy), else the copy
    in joblib < 1.6 (``joblib.externals.cloudpickle``). The launching process
    and its workers share the environment, so both ends pick the same one."""
    try:
        import cloudpickle as module
    except ImportError:
        from joblib.externals import cloudpickle as module
    return module


def worker_count(n_jobs: int, jobs: int) -> int:
    """Workers for a batch of ``jobs``: ``n_jobs``, -1 for every core this
    process may run on, never more than the jobs."""
    if not isinstance(n_jobs, int) or isinstance(n_jobs, bool) or (n_jobs < 1 and n_jobs != -1):
        raise ValueError(f"hydra.launcher.n_jobs must be a positive number of workers or -1 (every core), got {n_jobs!r}")
    if n_jobs == -1:
        n_jobs = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(n_jobs, jobs))


def start_method(requested: Optional[str]) -> str:
    import multiprocessing

    available = multiprocessing.get_all_start_methods()
    if requested is None:
        return "fork" if "fork" in available else "spawn"
    if requested not in START_METHODS:
        raise ValueError(f"hydra.launcher.start_method must be one of {START_METHODS} or null, got {requested!r}")
    if requested not in available:
        raise ValueError(f"hydra.launcher.start_method={requested} is not available here (this platform has {available})")
    return requested


def set_state(state: Any) -> None:
    """Hydra's state for ``execute_job``: (hydra_context, config,
    task_function), or those and the singletons' state pickled."""
    global _STATE, _PICKLED
    from hydra.core.singleton import Singleton

    _PICKLED = isinstance(state, bytes)
    if _PICKLED:  # by cloudpickle, which pickle.loads imports
        hydra_context, config, task_function, singletons = pickle.loads(state)
        Singleton.set_state(singletons)
    else:
        hydra_context, config, task_function = state
    _STATE = (hydra_context, config, task_function)


def _init_worker(state: Any, warm_up: Optional[str] = None) -> None:
    """A worker's start: Hydra's state (``set_state``; None: a worker forked
    from the warm server has it already); then ``warm_up_and_freeze``
    (done already in such a worker). An idle worker ignores Ctrl-C (the
    launching process handles it); a job takes it (``execute_job``), so its
    episode cleans up as in a plain run."""
    global _IN_WORKER
    _IN_WORKER = True
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if state is not None:
        set_state(state)
    warm_up_and_freeze(warm_up)


def warm_up_and_freeze(warm_up: Optional[str]) -> None:
    """``warm_up`` (a dotted path to a function of no arguments), if any,
    then ``freeze_imports``: what a process does before its first job, a
    pool worker or the launching process running the jobs itself. A warm-up
    that fails is logged and the process goes on: it only moves work a job
    would do anyway to before the first job. Once per process (a sweeper
    may launch several batches into the launching process)."""
    if _FROZEN:
        return
    if warm_up:
        try:
            from hydra.utils import get_method

            get_method(warm_up)()
        except Exception as err:  # noqa: BLE001  reported, never fatal
            log.warning(f"hydra.launcher.warm_up={warm_up} failed in process {os.getpid()}: {type(err).__name__}: {err}")
    freeze_imports()


def freeze_imports() -> None:
    """Move every object alive now (the imports, Hydra's state, what the
    warm-up loaded) out of the garbage collector's scans, once per process:
    they live as long as the process, and its jobs allocate enough to run
    the full collection a few times each (measured on the bench's sweep:
    0.3 s of the workers' 1.1 s of collection). In a forked worker this
    also leaves the parent's pages unwritten by the collector. Garbage alive
    now is frozen too; after research's warm-up a full collection, 47 ms,
    finds 7 unreachable objects, so none is run first."""
    global _FROZEN
    if not _FROZEN:
        import gc

        gc.freeze()
        _FROZEN = True


def _started() -> int:
    """A task that returns once its worker has started (and warmed up)."""
    return os.getpid()


def shared_merge(hydra_context, config, overrides: Sequence[str]) -> Optional[tuple]:
    """What the launching process can give a job's composition: the merge
    of its config groups that research.sweep.compose keeps here (the
    sweeper's check made it), when that composition is installed."""
    import sys

    compose = sys.modules.get("research.sweep.compose")
    if compose is None or not compose.installed():
        return None
    try:
        return compose.shareable(hydra_context.config_loader, config, list(overrides))
    except Exception:  # noqa: BLE001  the job composes (and reports) it itself
        return None


def execute_job(idx: int, overrides: Sequence[str], shared: Optional[tuple] = None) -> JobReturn | bytes:
    """One job, as hydra_joblib_launcher's ``execute_job`` runs it (its
    ``JobReturn``, pickled by cloudpickle in a worker that was sent its
    state pickled). ``shared``: a merge from the launching process
    (``shared_merge``). In a worker, Ctrl-C interrupts the job
    (KeyboardInterrupt) while it runs and is ignored between jobs."""

    assert _STATE is not None, "the worker was not initialised"
    hydra_context, config, task_function = _STATE
    if shared is not None:
        from research.sweep import compose as sweep_compose

        sweep_compose.adopt(shared)
    if not _IN_WORKER:
        return _execute(idx, overrides, hydra_context, config, task_function)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return _execute(idx, overrides, hydra_context, config, task_function)
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _execute(idx, overrides, hydra_context, config, task_function):
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.utils import run_job, setup_globals
    from omegaconf import open_dict

    setup_globals()
    sweep_config = hydra_context.config_loader.load_sweep_config(config, list(overrides))
    with open_dict(sweep_config):
        sweep_config.hydra.job.id = f"{sweep_config.hydra.job.name}_{idx}"
        sweep_config.hydra.job.num = idx
    HydraConfig.instance().set_config(sweep_config)
    ret = run_job(hydra_context=hydra_context, config=sweep_config, task_function=task_function,
                  job_dir_key="hydra.sweep.dir", job_subdir_key="hydra.sweep.subdir")
    ret = _sendable(ret)
    if _PICKLED:
        return cloudpickle().dumps(ret)
    return ret


def _sendable(ret: JobReturn) -> JobReturn:
    """A failed job's exception, replaced by a RuntimeError carrying its text
    when it cannot be pickled back to the launching process."""
    error = getattr(ret, "_return_value", None)
    if isinstance(error, BaseException):
        try:
            pickle.dumps(error)
        except Exception:
            import traceback

            text = "".join(traceback.format_exception(error))
            ret._return_value = RuntimeError(f"{type(error).__name__} (not picklable), raised in the job:\n{text}")
    return ret


def start_server(state: Any, warm_up: Optional[str] = None):
    """For the ``fork`` start method: a warm fork server (``_warm_fork``),
    forked now, which takes ``state`` (``set_state``) and runs
    ``warm_up_and_freeze`` while the launching process goes on (Hydra's
    sweeper checks the sweep's configs between the launcher's setup and its
    first launch). Workers forked from it (``start_pool``) start warm. Its
    ``stop()`` ends it once its workers are gone."""
    from . import _warm_fork

    def prepare() -> None:
        set_state(state)
        warm_up_and_freeze(warm_up)

    return _warm_fork.start(prepare)


def start_pool(state: Any, method: str, workers: int, warm_up: Optional[str] = None, server=None):
    """``workers`` processes, started now. ``fork``: forked from ``server``
    (``start_server``; a fork server is started for the pool when none is
    given, and stopped with it), warm and with Hydra's state from the start.
    ``forkserver``, ``spawn``: each gets ``state`` pickled and runs
    ``warm_up`` itself."""
    import multiprocessing
    import weakref
    from concurrent.futures import ProcessPoolExecutor

    own = None
    if method == "fork":
        from . import _warm_fork

        if server is None:
            server = own = start_server(state, warm_up)
        server.wait_ready()
        context, initargs = _warm_fork.WarmForkContext(server), (None, None)
    else:
        context, initargs = multiprocessing.get_context(method), (state, warm_up)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_init_worker, initargs=initargs)
    if own is not None:  # after the pool's workers (finalizers run in the reverse order of their creation)
        weakref.finalize(pool, own.stop)
    # the first submissions start every worker (one per submission while
    # there are fewer than ``workers``); if that fails or is interrupted,
    # the workers started are stopped
    try:
        for _ in range(workers):
            pool.submit(_started)
    except BaseException:
        stop_workers(pool, grace_s=0.0)
        raise
    return pool


def run_jobs(pool, job_overrides: Sequence[Sequence[str]], initial_job_idx: int,
             shared: Sequence[Optional[tuple]] = ()) -> list[JobReturn]:
    """Every job on ``pool``, its ``JobReturn`` in the jobs' order; job i
    sent with ``shared[i]`` (see ``execute_job``), if given. When a worker
    dies or the launching process is interrupted, the workers are stopped
    (``stop_workers``) and the error raised; for a dead worker it names the
    jobs that did not finish."""
    from concurrent.futures.process import BrokenProcessPool

    shared = list(shared) or [None] * len(job_overrides)
    try:
        futures = [pool.submit(execute_job, initial_job_idx + i, list(o), s)
                   for i, (o, s) in enumerate(zip(job_overrides, shared))]
        results = []
        for future in futures:
            try:
                result = future.result()
            except BrokenProcessPool as err:
                unfinished = [f"#{initial_job_idx + j} {' '.join(job_overrides[j])}"
                              for j, f in enumerate(futures) if not (f.done() and f.exception() is None)]
                raise RuntimeError(
                    f"a sweep worker process died (killed, or out of memory?); {len(unfinished)} job(s) did not "
                    f"finish: " + "; ".join(unfinished)) from err
            results.append(pickle.loads(result) if isinstance(result, bytes) else result)
    except BaseException:
        stop_workers(pool)
        raise
    return results


def stop_workers(pool, grace_s: float = 5.0, interrupt_s: float = 10.0) -> None:
    """Cancel the jobs not started and stop the workers: those still alive
    after ``grace_s`` (a Ctrl-C in a terminal reaches the workers too, and
    their jobs stop by themselves) get a SIGINT, which interrupts their job
    as in a plain run; those alive ``interrupt_s`` later are terminated."""
    import time

    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for wait_s, stop in ((grace_s, lambda p: os.kill(p.pid, signal.SIGINT)), (interrupt_s, lambda p: p.terminate())):
        deadline = time.monotonic() + wait_s
        for p in processes:
            p.join(max(0.0, deadline - time.monotonic()))
        alive = [p for p in processes if p.is_alive()]
        if not alive:
            return
        for p in alive:
            try:
                stop(p)
            except (ProcessLookupError, ValueError):
                pass
    for p in processes:
        p.join(1.0)
