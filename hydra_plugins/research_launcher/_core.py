"""The launcher's pool of forked workers, in a module Hydra's plugin scan
leaves alone (the scan executes every module of hydra_plugins whose name
does not start with an underscore, again if it was imported already).

Only the public API of ``multiprocessing`` is used: ``Process`` of the
``fork`` context, ``Pipe``, ``connection.wait``. Each worker is forked from
the launching process, so it starts with Hydra's state (the config loader,
the sweep's config, the task function) in its memory: nothing of it is
pickled. A job goes to a worker as its number and override strings; the
worker gets the job's config from its ``Composer`` (Hydra's
``load_sweep_config``, or a copy of an earlier job's config where that is
the same), runs it as Hydra's joblib launcher does (``run_job``) and sends
back the ``JobReturn``. ``Lanes`` decides which worker runs which job.

A worker dies with the launching process: on Linux it asks the kernel for
SIGKILL when its parent dies (``prctl(PR_SET_PDEATHSIG)`` through ctypes),
elsewhere a thread of it polls its parent's pid every half second.
"""

from __future__ import annotations

import gc
import logging
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from multiprocessing.connection import wait
from typing import Optional, Sequence

from hydra.core.utils import JobReturn, JobStatus

log = logging.getLogger(__name__)

PR_SET_PDEATHSIG = 1  # linux/prctl.h


def worker_count(n_jobs: int, jobs: int) -> int:
    """Workers for ``jobs``: ``n_jobs``, -1 for every core this process may
    run on, never more than the jobs."""
    if not isinstance(n_jobs, int) or isinstance(n_jobs, bool) or (n_jobs < 1 and n_jobs != -1):
        raise ValueError(f"hydra.launcher.n_jobs must be a positive number of workers or -1 (every core), got {n_jobs!r}")
    if n_jobs == -1:
        n_jobs = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(n_jobs, jobs))


def die_with_parent(parent_pid: int) -> None:
    """Make this process end when ``parent_pid`` (its parent) ends, however
    that ends (SIGKILL included), so no worker outlives a killed sweep."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    except (OSError, AttributeError):  # not Linux: watch the parent's pid instead
        def watch() -> None:
            while os.getppid() == parent_pid:
                time.sleep(0.5)
            os.kill(os.getpid(), signal.SIGKILL)

        threading.Thread(target=watch, name="parent-watch", daemon=True).start()
    if os.getppid() != parent_pid:  # the parent died before the request: nobody would tell us
        os._exit(1)


def _interrupted(signum, frame):
    """SIGINT in a job: a KeyboardInterrupt, as in a plain run, once; a
    second one (Ctrl-C reaches the worker and the launching process passes
    it on) does not interrupt the job's cleanup."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


def _worker(conn, parent_pid: int, state: tuple, warm_up: Optional[str], reuse: bool) -> None:
    """A worker's life: warm up, then run the jobs it is sent until it is
    sent None. Idle, it ignores SIGINT (the launching process decides)."""
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    hydra_context, config, task_function = state
    if warm_up:
        try:
            from hydra.utils import get_method

            get_method(warm_up)()
        except Exception as err:  # noqa: BLE001  reported, never fatal: a job loads the same itself
            log.warning(f"hydra.launcher.warm_up={warm_up} failed in process {os.getpid()}: {type(err).__name__}: {err}")
    # what lives as long as the worker (imports, Hydra's state, the warm-up's
    # loads) out of the collector's scans: a job allocates enough to run the
    # full collection a few times
    gc.freeze()
    composer = Composer(hydra_context, config, reuse)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        idx, overrides = task
        signal.signal(signal.SIGINT, _interrupted)
        try:
            ret = execute_job(idx, overrides, hydra_context, task_function, composer)
        except KeyboardInterrupt:
            return  # the job cleaned up; the launching process is stopping the sweep
        finally:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        conn.send(sendable(ret))


class Composer:
    """Each job's config, as Hydra's ``load_sweep_config`` composes it, for
    less: a job that differs from an earlier one only in the values of plain
    config keys (``seed=3`` after ``seed=2``) gets a copy of that job's
    composed config with those values set, as Hydra sets a value override
    once the defaults are merged (``OmegaConf.update``); every other job is
    composed by Hydra. Composing costs about 20 times a copy, and a sweep of
    short episodes spends a third of its time in it otherwise.

    A key qualifies only if it is no config group, no ``hydra`` key and is
    left out of ``hydra.job.override_dirname`` (its exclude_keys), its value
    a scalar, its override plain (no ``+``, ``++``, ``~`` or ``@``) and given
    once; where setting it fails, Hydra composes the job and reports the
    error. The first copy a worker makes is also composed by Hydra and
    compared: if they differ (a Hydra release composing otherwise), the
    worker says so and lets Hydra compose every job."""

    LIMIT = 64  # composed configs kept; a grid's innermost parameter needs one

    def __init__(self, hydra_context, config, reuse: bool = True) -> None:
        self.context = hydra_context
        self.config = config
        self.reuse = reuse
        self.checked = False
        self.templates: dict[tuple, tuple[list, object]] = {}
        self._groups: Optional[frozenset] = None
        self._parser = None

    def compose(self, overrides: Sequence[str]):
        parsed = self._parse(overrides) if self.reuse else None
        shape = None if parsed is None else tuple(
            ("value", o.key_or_group) if plain else ("line", o.input_line) for o, plain in parsed)
        if shape is not None and shape in self.templates:
            derived = self._derive(*self.templates[shape], parsed)
            if derived is not None:
                if self.checked:
                    return derived
                composed = self.context.config_loader.load_sweep_config(self.config, list(overrides))
                self._check(derived, composed, overrides)
                return composed
        config = self.context.config_loader.load_sweep_config(self.config, list(overrides))
        if shape is not None and self._copyable(config, parsed):
            import copy

            while len(self.templates) >= self.LIMIT:
                del self.templates[next(iter(self.templates))]
            self.templates[shape] = (parsed, copy.deepcopy(config))
        return config

    def _parse(self, overrides: Sequence[str]) -> Optional[list]:
        """Each override and whether it qualifies (class docstring); None if
        Hydra's parser refuses one (Hydra then reports it)."""
        if self._parser is None:
            from hydra.core.override_parser.overrides_parser import OverridesParser

            self._parser = OverridesParser.create()
        try:
            parsed = self._parser.parse_overrides(list(overrides))
        except Exception:  # noqa: BLE001  Hydra's composition raises it with its own message
            return None
        keys = [o.key_or_group for o in parsed]
        return [(o, keys.count(o.key_or_group) == 1 and self._plain(o)) for o in parsed]

    def _plain(self, o) -> bool:
        return (o.package is None and not (o.is_delete() or o.is_add() or o.is_force_add())
                and not o.is_hydra_override() and not o.is_sweep_override()
                and isinstance(o.value(), (str, int, float, bool, type(None)))
                and o.key_or_group not in self.groups())

    def groups(self) -> frozenset:
        """Every config group of the config's search path ("planner", "hydra/launcher", ...)."""
        if self._groups is None:
            found, todo = set(), [""]
            while todo:
                parent = todo.pop()
                for name in self.context.config_loader.list_groups(parent):
                    group = f"{parent}/{name}" if parent else name
                    found.add(group)
                    todo.append(group)
            self._groups = frozenset(found)
        return self._groups

    @staticmethod
    def _copyable(config, parsed: list) -> bool:
        """Whether jobs like this one can be copies of its config: none of
        its plain keys names the run's directory (``override_dirname``)."""
        excluded = set(config.hydra.job.config.override_dirname.exclude_keys)
        return all(o.key_or_group in excluded for o, plain in parsed if plain)

    @staticmethod
    def _derive(template_parsed: list, template, parsed: list):
        """``template``'s copy with ``parsed``'s plain values set, or None
        where setting one fails."""
        import copy

        from omegaconf import OmegaConf

        config = copy.deepcopy(template)
        task = config.hydra.overrides.task
        lines = list(task)
        try:
            for (old, plain), (new, _) in zip(template_parsed, parsed):
                if not plain or old.input_line == new.input_line:
                    continue
                if lines.count(old.input_line) != 1:
                    return None
                OmegaConf.update(config, new.key_or_group, new.value(), merge=True)
                task[lines.index(old.input_line)] = new.input_line
        except Exception:  # noqa: BLE001  Hydra composes the job and reports what is wrong
            return None
        return config

    def _check(self, derived, composed, overrides: Sequence[str]) -> None:
        from omegaconf import OmegaConf

        self.checked = True
        if OmegaConf.to_container(derived, resolve=False) != OmegaConf.to_container(composed, resolve=False):
            self.reuse = False
            self.templates.clear()
            log.warning("hydra.launcher.reuse_composition: a copied config differs from Hydra's composition "
                        f"of the same job ({' '.join(overrides)}); this worker lets Hydra compose every job")


def execute_job(idx: int, overrides: Sequence[str], hydra_context, task_function, composer: Composer) -> JobReturn:
    """One job, as hydra_joblib_launcher's ``execute_job`` runs it (its
    config from ``composer``), less its ``HydraConfig.set_config``:
    ``run_job`` sets the job's config itself before it reads it, and each
    set is a deep copy."""
    from hydra.core.utils import run_job, setup_globals
    from omegaconf import open_dict

    setup_globals()
    try:
        sweep_config = composer.compose(overrides)
    except Exception as err:  # noqa: BLE001  a combination the sweeper's check did not compose
        return failed(overrides, err)
    with open_dict(sweep_config):
        sweep_config.hydra.job.id = f"{sweep_config.hydra.job.name}_{idx}"
        sweep_config.hydra.job.num = idx
    return run_job(hydra_context=hydra_context, config=sweep_config, task_function=task_function,
                   job_dir_key="hydra.sweep.dir", job_subdir_key="hydra.sweep.subdir")


def failed(overrides: Sequence[str], error: BaseException) -> JobReturn:
    """A failed job's ``JobReturn`` (Hydra's sweepers raise ``error`` from it)."""
    ret = JobReturn(overrides=list(overrides), status=JobStatus.FAILED)
    ret.return_value = error
    return ret


def sendable(ret: JobReturn) -> JobReturn:
    """``ret``, its failed job's exception replaced by a RuntimeError
    carrying its text when it cannot be pickled back."""
    if ret.status == JobStatus.FAILED:
        error = _error_of(ret)
        try:
            pickle.dumps(error)
        except Exception:  # noqa: BLE001  any reason it cannot travel
            text = "".join(traceback.format_exception(error))
            ret.return_value = RuntimeError(f"{type(error).__name__} (not picklable), raised in the job:\n{text}")
    return ret


def _error_of(ret: JobReturn) -> BaseException:
    import contextlib
    import io

    try:
        with contextlib.redirect_stderr(io.StringIO()):  # return_value announces the error on stderr
            ret.return_value
    except BaseException as error:  # noqa: BLE001  the job's own
        return error
    raise AssertionError("a failed JobReturn returned a value")


class Worker:
    """One forked worker process and the launching process's end of its pipe."""

    def __init__(self, context, state: tuple, warm_up: Optional[str], reuse: bool) -> None:
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_worker, args=(child, os.getpid(), state, warm_up, reuse),
                                       name="sweep-worker", daemon=True)
        self.process.start()
        child.close()
        self.job: Optional[int] = None  # the index (in the batch) of the job it runs
        self.jobs_done = 0

    def give(self, index: int, idx: int, overrides: Sequence[str]) -> None:
        self.job = index
        self.conn.send((idx, list(overrides)))

    def retire(self) -> None:
        try:
            self.conn.send(None)
        except OSError:
            pass  # gone already
        self.conn.close()


class Lanes:
    """Which job a worker runs next: each worker its own run of consecutive
    jobs (a grid's innermost parameter varies fastest, so neighbouring jobs
    differ in one value and a worker copies its last config for them,
    ``Composer``), and a worker whose run is done takes the later half of
    the longest run left, so none idles while another has jobs waiting."""

    def __init__(self, jobs: int, workers: int) -> None:
        bounds = [jobs * k // workers for k in range(workers + 1)]
        self.runs = [[bounds[k], bounds[k + 1]] for k in range(workers)]  # [next, end) per worker

    def next(self, worker: int) -> Optional[int]:
        run = self.runs[worker]
        if run[0] == run[1]:
            longest = max(self.runs, key=lambda r: r[1] - r[0])
            left = longest[1] - longest[0]
            if left == 0:
                return None
            run[:] = [longest[0] + left // 2, longest[1]]
            longest[1] = run[0]
        run[0] += 1
        return run[0] - 1


class Pool:
    """``workers`` forked processes, each replaced by a fresh one after
    ``jobs_per_worker`` jobs (None: never)."""

    def __init__(self, state: tuple, workers: int, warm_up: Optional[str] = None,
                 jobs_per_worker: Optional[int] = None, reuse_composition: bool = True) -> None:
        import multiprocessing

        self.context = multiprocessing.get_context("fork")
        self.state, self.warm_up, self.jobs_per_worker = state, warm_up, jobs_per_worker
        self.reuse = reuse_composition
        self.workers: list[Worker] = []
        try:
            for _ in range(workers):
                self.workers.append(Worker(self.context, state, warm_up, self.reuse))
        except BaseException:
            self.stop()
            raise

    def run(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> list[JobReturn]:
        """Every job, its ``JobReturn`` in the jobs' order. A worker that
        dies stops the sweep with an error naming the jobs that did not
        finish; an interrupt stops the workers and is raised."""
        results: list[Optional[JobReturn]] = [None] * len(job_overrides)
        lanes = Lanes(len(job_overrides), len(self.workers))
        try:
            for slot, w in enumerate(self.workers):
                i = lanes.next(slot)
                if i is not None:
                    w.give(i, initial_job_idx + i, job_overrides[i])
            while any(w.job is not None for w in self.workers):
                busy = {w.conn: w for w in self.workers if w.job is not None}
                for conn in wait(list(busy)):
                    w = busy[conn]
                    try:
                        ret = conn.recv()
                    except (EOFError, OSError) as err:
                        unfinished = [f"#{initial_job_idx + j} {' '.join(job_overrides[j])}"
                                      for j, r in enumerate(results) if r is None]
                        raise RuntimeError(
                            f"a sweep worker process died (killed, or out of memory?); {len(unfinished)} job(s) "
                            f"did not finish: " + "; ".join(unfinished)) from err
                    results[w.job] = ret
                    w.job = None
                    w.jobs_done += 1
                    slot = self.workers.index(w)
                    i = lanes.next(slot)
                    if i is None:
                        continue
                    if self.jobs_per_worker is not None and w.jobs_done >= self.jobs_per_worker:
                        # a fresh worker for the next jobs: memory a worker
                        # keeps from job to job stays bounded
                        w = self._replace(w)
                    w.give(i, initial_job_idx + i, job_overrides[i])
        except BaseException:
            self.stop()
            raise
        return results  # type: ignore[return-value]

    def _replace(self, old: Worker) -> Worker:
        old.retire()
        new = Worker(self.context, self.state, self.warm_up, self.reuse)
        self.workers[self.workers.index(old)] = new
        return new  # the old one exits by itself; multiprocessing reaps it

    def stop(self, interrupt_s: float = 10.0, again_s: float = 0.5) -> None:
        """Stop every worker: an idle one is told to exit; one in a job gets
        a SIGINT, which interrupts its job as Ctrl-C interrupts a plain run
        (its cleanup runs), and again every ``again_s`` while it is alive: a
        worker that has just been sent its job ignores SIGINT until it
        starts it, and a later one cannot cut its cleanup short (the job's
        handler ignores every SIGINT after the first). Whatever is alive
        ``interrupt_s`` later is killed."""
        busy = [w for w in self.workers if w.job is not None]
        for w in self.workers:
            w.retire()
        deadline = time.monotonic() + interrupt_s
        while busy and time.monotonic() < deadline:
            for w in busy:
                try:
                    os.kill(w.process.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
            wait([w.process.sentinel for w in busy], timeout=min(again_s, max(0.0, deadline - time.monotonic())))
            busy = [w for w in busy if w.process.is_alive()]
        for w in self.workers:
            w.process.join(max(0.0, deadline - time.monotonic()))
        for w in self.workers:
            if w.process.is_alive():
                w.process.kill()
                w.process.join(1.0)
        self.workers = []


def platform_has_fork() -> bool:
    import multiprocessing

    return "fork" in multiprocessing.get_all_start_methods() and sys.platform != "win32"
