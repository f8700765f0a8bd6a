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

import json
import logging
import os
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

log = logging.getLogger(__name__)

PROGRESS_DIR = ".progress"
TOTAL_FILE = "total.json"


def sweep_size(config: DictConfig) -> int | None:
    """The number of jobs the basic sweeper will launch: the product of the
    sweep parameters (``hydra.sweeper.params``, then the command line, as the
    basic sweeper merges them), or the sweeper's ``n_trials`` (Optuna). None
    when it cannot be told."""
    sweeper = config.hydra.get("sweeper", {})
    if sweeper.get("n_trials") is not None:
        return int(sweeper.n_trials)
    try:
        from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
        from hydra.core.override_parser.overrides_parser import OverridesParser

        params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
        params += list(config.hydra.overrides.task)
        overrides = OverridesParser.create().parse_overrides(params)
        return len(BasicSweeper.split_arguments(overrides, None)[0])
    except Exception:  # an override syntax only the full config loader knows
        return None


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
    failed = sorted(n for n, m in markers.items() if m["status"] != "ok")
    ok = len(markers) - len(failed)
    head = f"[progress] {len(markers)}/{total if total is not None else '?'} jobs done ({ok} ok, {len(failed)} failed"
    if failed:
        shown = "; ".join(f"#{n} {markers[n]['overrides']}" for n in failed[:3])
        more = f"; and {len(failed) - 3} more" if len(failed) > 3 else ""
        head += f": {shown}{more}"
    return head + ")"


def _write_atomic(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    tmp.write_text(json.dumps(data))
    os.replace(tmp, path)


class SweepProgress(Callback):
    """Counts finished jobs of a multirun on disk and reports after each."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        root = Path(str(config.hydra.sweep.dir)) / PROGRESS_DIR
        root.mkdir(parents=True, exist_ok=True)
        for stale in root.glob("job_*.json"):  # a rerun into the same directory starts afresh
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
            # the exception itself: the public return_value re-raises it
            error = job_return._return_value
            marker["error"] = f"{type(error).__name__}: {error}"
        _write_atomic(root / f"job_{num}.json", marker)
        log.info(progress_line(*read_progress(sweep_dir)))

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        line = progress_line(*read_progress(Path(str(config.hydra.sweep.dir))))
        log.info(line.replace("[progress]", "[progress] sweep finished:"))
