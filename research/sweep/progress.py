"""Progress of a running sweep: jobs done / total and failures, as a Hydra callback.

Hydra calls ``on_job_end`` in whatever process ran the job (the main process
for the basic launcher, a joblib worker, a Ray worker), so the callback keeps
its count on disk, not in memory: every finished job leaves a marker file in
``<sweep dir>/.progress/``, and the line it prints counts the markers. The
total is worked out once, in the main process, from the sweep's overrides
(``on_multirun_start``). The markers also tell, after the fact, which jobs
failed (``python -m research.aggregate`` names them).

Enable it with

    hydra:
      callbacks:
        progress:
          _target_: research.sweep.progress.SweepProgress

(``experiment=benchmark`` does). The lines go to Hydra's log (the console,
and each job's run.log):

    [progress] 37/800 jobs done (36 ok, 1 failed: #12 planner=orca family=crowd seed=3)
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
from omegaconf import DictConfig

from research.sweep.grid import sweep_size

log = logging.getLogger(__name__)

PROGRESS_DIR = ".progress"
TOTAL_FILE = "total.json"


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


class SweepProgress(Callback):
    """Counts finished jobs of a multirun on disk and reports after each."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        root = Path(str(config.hydra.sweep.dir)) / PROGRESS_DIR
        root.mkdir(parents=True, exist_ok=True)
        for stale in [*root.glob("job_*.json"), *root.glob("failed_*.json")]:  # a rerun starts afresh
            stale.unlink()
        total = sweep_size(config)
        _write_atomic(root / TOTAL_FILE, {"total": total})
        log.info(f"[progress] 0/{total if total is not None else '?'} jobs")

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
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
