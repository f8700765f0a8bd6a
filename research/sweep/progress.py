"""Progress of a running sweep: jobs done / total and failures, as a Hydra callback.

Hydra calls ``on_job_end`` in whatever process ran the job (the main process
for the basic launcher, a joblib worker, a Ray worker), so the callback keeps
its count on disk, not in memory: every finished job leaves a marker file in
``<sweep dir>/.progress/``, and the line it prints counts the markers. The
total is worked out from the sweep's overrides as its first job starts
(nothing is written before: Hydra may still refuse the sweep's launcher).
The markers also tell, after the fact, which jobs failed
(``python -m research.aggregate`` names them).

conf/config.yaml enables it for every sweep of ``python -m research.run``:

    hydra:
      callbacks:
        progress:
          _target_: research.sweep.progress.SweepProgress

The lines go to Hydra's log (the console, and each job's run.log):

    [progress] 37/800 jobs done (36 ok, 1 failed: #12 planner=orca family=crowd seed=3)

As each job starts it leaves ``start_<num>.json`` (its overrides and output
directory) beside them: a job that starts and is killed before it claims its
directory is then known to have started.

The sweep's status: ``plan.json`` (every job's number and overrides,
written before any job's task runs: by ``hydra/sweeper=grid``, which the
experiments use, as it launches, or here as the first job starts for
Hydra's basic sweeper, whose jobs are the same grid, ``research.sweep.grid``)
names what should exist; ``sweep_status`` gives every planned job's status (complete,
incomplete, failed, never started: research.episode.completeness) from the
plan, the run directories (each run's ``job.json`` names its job) and these
markers. Without a plan (a directory of single runs, or an optimising
sweeper's sweep, whose trials are drawn as it goes) it classifies every run
directory found.
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import os
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from hydra.types import RunMode
from omegaconf import DictConfig

from research.sweep.grid import grid, sweep_lines, sweep_size

log = logging.getLogger(__name__)

PROGRESS_DIR = ".progress"

TOTAL_FILE = "total.json"
PLAN_FILE = "plan.json"
# the files that make a directory a run's (".hydra": sweeps from before job.json)
RUN_MARKERS = ("job.json", "metrics.json", "config.yaml", ".run.lock", ".hydra")
SKIPPED = ("aggregate", PROGRESS_DIR)  # not runs: the aggregation's output, the markers


def read_progress(sweep_dir: Path) -> tuple[int | None, dict[int, dict]]:
    """(total or None, job number -> marker) of a sweep directory."""
    root = Path(sweep_dir) / PROGRESS_DIR
    total = None
    if (root / TOTAL_FILE).is_file():
        total = json.loads((root / TOTAL_FILE).read_text()).get("total")
    markers = {}
    for path in root.glob("job_*.json"):
        try:
            marker = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            continue  # being written by another worker: counted next time
        markers[int(marker["num"])] = marker
    return total, markers


def progress_line(total: int | None, markers: dict[int, dict]) -> str:
    return _line(total, len(markers), {n: m for n, m in markers.items() if m["status"] != "ok"})


def _line(total: int | None, done: int, failures: dict[int, dict]) -> str:
    failed = sorted(failures)
    head = f"[progress] {done}/{total if total is not None else '?'} jobs done ({done - len(failed)} ok, {len(failed)} failed"
    if failed:
        shown = "; ".join(f"#{n} {failures[n]['overrides']}" for n in failed[:3])
        more = f"; and {len(failed) - 3} more" if len(failed) > 3 else ""
        head += f": {shown}{more}"
    return head + ")"


def running_line(sweep_dir: Path) -> str:
    """``progress_line`` of a running sweep, reading only the failed jobs'
    markers (``failed_<num>.json``, written besides their ``job_<num>.json``):
    every job prints it, and reading every marker each time would cost the
    sweep a time quadratic in its jobs."""
    root = Path(sweep_dir) / PROGRESS_DIR
    names = os.listdir(root)
    total = json.loads((root / TOTAL_FILE).read_text()).get("total") if TOTAL_FILE in names else None
    done = sum(1 for n in names if n.startswith("job_") and n.endswith(".json"))
    failures = {}
    for name in names:
        if name.startswith("failed_") and name.endswith(".json"):
            try:
                marker = json.loads((root / name).read_text())
            except (OSError, json.JSONDecodeError):
                continue
            failures[int(marker["num"])] = marker
    return _line(total, done, failures)


def _write_atomic(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    tmp.write_text(json.dumps(data))
    os.replace(tmp, path)


def job_error(job_return: JobReturn) -> str:
    """A failed job's exception, ``Type: message``: the public
    ``return_value`` raises it (and writes a line to stderr, which the
    sweeper writes again when it reads the results)."""
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            job_return.return_value
    except Exception as error:  # noqa: BLE001  the job's own error, whatever it is
        return f"{type(error).__name__}: {error}"
    return "unknown"


def basic_sweeper() -> str:
    """The ``_target_`` of Hydra's basic sweeper, from its config in Hydra's
    ConfigStore (``hydra/sweeper=basic``)."""
    from hydra.core.config_store import ConfigStore
    from hydra.core.plugins import Plugins

    Plugins.instance()  # Hydra's own plugins register their configs as they load
    return str(ConfigStore.instance().load("hydra/sweeper/basic.yaml").node._target_)


def write_plan(sweep_dir: Path, jobs, initial_job_idx: int = 0) -> Path:
    """Write ``<sweep_dir>/plan.json``: every job's number and overrides, in
    launch order, atomically."""
    import time

    sweep_dir = Path(sweep_dir)
    sweep_dir.mkdir(parents=True, exist_ok=True)
    plan = {"total": len(jobs), "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "jobs": [{"num": initial_job_idx + i, "overrides": list(o)} for i, o in enumerate(jobs)]}
    _write_atomic(sweep_dir / PLAN_FILE, plan)
    return sweep_dir / PLAN_FILE


def read_plan(sweep_dir: Path) -> list[dict] | None:
    """The planned jobs (``num``, ``overrides``) of a sweep dir; None without
    a readable plan."""
    try:
        plan = json.loads((Path(sweep_dir) / PLAN_FILE).read_text())
        return [{"num": int(j["num"]), "overrides": list(j["overrides"])} for j in plan["jobs"]]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def read_starts(sweep_dir: Path) -> dict[int, dict]:
    """job number -> start marker of a sweep dir."""
    starts = {}
    for path in (Path(sweep_dir) / PROGRESS_DIR).glob("start_*.json"):
        try:
            marker = json.loads(path.read_text())
            starts[int(marker["num"])] = marker
        except (OSError, ValueError, KeyError):
            continue
    return starts


def run_dirs(root: Path, log_name: str = "episode.rrd") -> list[Path]:
    """Every directory under ``root`` (``root`` too) holding a run's file."""
    root = Path(root)
    found = set()
    for marker in (*RUN_MARKERS, log_name, f"{log_name}.partial"):
        for p in root.rglob(marker):
            d = p.parent.parent if p.parent.name == ".hydra" else p.parent  # .hydra/config.yaml is Hydra's
            if not set(d.relative_to(root).parts[:1]) & set(SKIPPED):
                found.add(d)
    return sorted(found)


def sweep_status(root: Path, log_name: str = "episode.rrd", decode: bool = False):
    """(plan or None, one ``RunStatus`` per planned job in plan order, then
    one per directory outside the plan); see the module docstring. A job the
    progress callback saw fail is failed whatever its directory holds."""
    import dataclasses

    from research.episode.completeness import COMPLETE, FAILED, INCOMPLETE, NEVER_STARTED, RunStatus
    from research.episode.rundir import read_job
    from research.log.status import classify

    root = Path(root).resolve()
    plan = read_plan(root)
    _, ends = read_progress(root)
    starts = read_starts(root)
    dirs = [d.resolve() for d in run_dirs(root, log_name)]
    by_num: dict[int, list[Path]] = {}
    for d in dirs:
        job = read_job(d)
        if job is not None and job.get("num") is not None:
            by_num.setdefault(int(job["num"]), []).append(d)
    for num, marker in [*starts.items(), *ends.items()]:
        d = (root / marker.get("output_dir", "")).resolve()
        if d != root and d.is_dir() and d not in by_num.setdefault(num, []) and read_job(d) is None:
            by_num[num].append(d)
    statuses: list = []
    used: set[Path] = set()

    def failed(num, marker, d, overrides) -> RunStatus:
        return RunStatus(d, FAILED, f"job #{num} failed: {marker.get('error', '?')}", None,
                         read_job(d) if d else None, num, tuple(overrides))

    if plan is None:
        for d in dirs:
            statuses.append(classify(d, log_name, None, decode))
        index = {s.path: i for i, s in enumerate(statuses)}
        for num, marker in sorted(ends.items()):
            if marker["status"] == "ok":
                continue
            d = (root / marker.get("output_dir", "")).resolve()
            entry = failed(num, marker, d if d.is_dir() else None, marker.get("overrides", "").split())
            if d in index:
                statuses[index[d]] = entry
            else:
                statuses.append(entry)
        return None, statuses
    for entry in plan:
        num, overrides = entry["num"], entry["overrides"]
        found = by_num.get(num, [])
        used.update(found)
        end = ends.get(num)
        if end is not None and end["status"] != "ok":
            statuses.append(failed(num, end, found[0] if found else None, overrides))
            continue
        if not found:
            if num in starts:
                reason = f"job #{num} started (in {starts[num].get('output_dir')}) and left nothing"
                statuses.append(RunStatus(None, INCOMPLETE, reason, None, None, num, tuple(overrides)))
            else:
                statuses.append(RunStatus(None, NEVER_STARTED, f"job #{num} never started", None, None, num,
                                          tuple(overrides)))
            continue
        results = [classify(d, log_name, entry, decode) for d in found]
        statuses.append(next((r for r in results if r.status == COMPLETE), results[0]))
    planned = {e["num"] for e in plan}
    for d in dirs:
        if d in used:
            continue
        s = classify(d, log_name, None, decode)
        job = s.job or {}
        why = (f"job #{job['num']} is not in plan.json" if job.get("num") is not None and job["num"] not in planned
               else "not a job of this sweep's plan.json (left by an earlier sweep or another run?)")
        statuses.append(dataclasses.replace(s, status=INCOMPLETE, reason=why + (f"; {s.reason}" if s.reason else "")))
    return plan, statuses


class SweepProgress(Callback):
    """Counts finished jobs of a multirun on disk and reports after each."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        """The line "0/N jobs", and a rerun's old markers removed. Nothing is
        created yet: Hydra calls this before it sets up the sweeper and the
        launcher, which may still refuse the sweep (a bad setting) and must
        then leave no directory behind."""
        root = Path(str(config.hydra.sweep.dir)) / PROGRESS_DIR
        for stale in [*root.glob("job_*.json"), *root.glob("failed_*.json"), *root.glob("start_*.json"),
                      root / TOTAL_FILE, root.parent / PLAN_FILE]:  # a rerun starts afresh
            stale.unlink(missing_ok=True)
        # worked out here, from the sweep's overrides (a job's config holds its
        # own only), and written as the first job starts: the workers get
        # this callback forked or pickled with Hydra's state
        self.total = sweep_size(config)
        self.plan = None
        if str(config.hydra.sweeper.get("_target_", "")) == basic_sweeper():
            try:
                self.plan = grid(sweep_lines(config))
            except Exception as err:  # noqa: BLE001  an override only the sweeper's own parser expands
                log.warning(f"[progress] no plan.json for this sweep ({type(err).__name__}: {err}): "
                            f"aggregate classifies its run directories one by one")
        log.info(f"[progress] 0/{self.total if self.total is not None else '?'} jobs")

    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        """The job's start marker; with the sweep's first job, its total and,
        for Hydra's basic sweeper, its plan (hydra/sweeper=grid writes its
        own as it launches): both before any job's task runs."""
        if config.hydra.mode != RunMode.MULTIRUN:
            return
        sweep_dir = Path(str(config.hydra.sweep.dir))
        root = sweep_dir / PROGRESS_DIR
        root.mkdir(parents=True, exist_ok=True)
        if not (root / TOTAL_FILE).is_file():
            _write_atomic(root / TOTAL_FILE, {"total": getattr(self, "total", None)})
        if getattr(self, "plan", None) is not None and not (sweep_dir / PLAN_FILE).is_file():
            write_plan(sweep_dir, self.plan)
        num = int(config.hydra.job.num)
        _write_atomic(root / f"start_{num}.json", {
            "num": num,
            "overrides": " ".join(config.hydra.overrides.task),
            "output_dir": os.path.relpath(str(config.hydra.runtime.output_dir), sweep_dir),
        })

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
        if config.hydra.mode != RunMode.MULTIRUN:
            return
        sweep_dir = Path(str(config.hydra.sweep.dir))
        root = sweep_dir / PROGRESS_DIR
        root.mkdir(parents=True, exist_ok=True)
        num = int(config.hydra.job.num)
        status = "ok" if job_return.status == JobStatus.COMPLETED else "failed"
        marker = {
            "num": num,
            "status": status,
            "overrides": " ".join(job_return.overrides or []),
            "output_dir": os.path.relpath(str(config.hydra.runtime.output_dir), sweep_dir),
        }
        if status != "ok":
            marker["error"] = job_error(job_return)
            _write_atomic(root / f"failed_{num}.json", marker)
        _write_atomic(root / f"job_{num}.json", marker)
        log.info(running_line(sweep_dir))

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        line = progress_line(*read_progress(Path(str(config.hydra.sweep.dir))))
        log.info(line.replace("[progress]", "[progress] sweep finished:"))
