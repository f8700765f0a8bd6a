"""A run directory belongs to one run at a time, and holds one run's results.

``claim(out_dir, overwrite)`` is held for the whole run: an exclusive,
non-blocking ``flock`` on ``out_dir/.run.lock``, taken before the run writes
anything. A second process that finds the directory claimed stops with one
line naming the holder (its pid, host and start time, written into the lock
file). A directory that already holds a run's results is refused unless the
user asked to overwrite them; then they are removed before the new run
starts, so that old and new results can never sit side by side.

The lock file stays after the run: removing it would let a process that
opened it a moment before lock a file no longer in the directory. The kernel
drops a ``flock`` when its holder exits, however it exits.

``record_job(out_dir, job)`` writes the run's own provenance, ``job.json``
beside the lock, atomically, as soon as the run holds the directory (Hydra's
``.hydra/`` is turned off: Hydra writes it before the lock, so two runs
forced into one directory mixed it). It holds the job's number in its sweep
(null for a single run), its overrides as typed, the sweep directory, the
group choices, the start time and the SHA-256 of the config the run will
write (research.episode.completeness checks a run against it).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil
import socket
import time
from collections.abc import Iterator
from pathlib import Path

from research.config import ConfigError

LOCK = ".run.lock"
JOB = "job.json"
# What a finished or interrupted run leaves: its results and their temporary
# forms. job.json and Hydra's job log describe the job, not a result.
RESULTS = ("metrics.json", "config.yaml")
RESULT_SUFFIXES = (".rrd", ".partial")


class RunDirInUse(ConfigError):
    """Another live process holds the run directory."""


def results_in(out_dir: Path, log_name: str = "episode.rrd") -> list[Path]:
    """The result files (and their temporary forms) in ``out_dir``."""
    if not out_dir.is_dir():
        return []
    names = (*RESULTS, log_name)
    return sorted(p for p in out_dir.iterdir()
                  if p.name.endswith(RESULT_SUFFIXES) or any(p.name.startswith(n) for n in names))


def _holder(lock: Path) -> str:
    try:
        info = json.loads(lock.read_text() or "{}")
    except (OSError, ValueError):
        return "another process"
    return f"pid {info.get('pid', '?')} on {info.get('host', '?')} (since {info.get('started', '?')})"


@contextlib.contextmanager
def claim(out_dir: Path, overwrite: bool = False, log_name: str = "episode.rrd") -> Iterator[Path]:
    """Hold ``out_dir`` for one run; see the module docstring. Raises
    RunDirInUse, or ConfigError when it holds results and ``overwrite`` is
    false; both before anything is written besides the lock file."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(out_dir / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as err:
        raise ConfigError(f"run directory {out_dir} cannot be written: {err.strerror or err}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            if err.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise
            raise RunDirInUse(f"run directory {out_dir} is in use by {_holder(out_dir / LOCK)}; "
                              f"give this run another directory (hydra.run.dir=...)") from None
        old = results_in(out_dir, log_name)
        if old and not overwrite:
            raise ConfigError(
                f"run directory {out_dir} already holds a run's results ({', '.join(p.name for p in old)}); "
                f"pass overwrite=true to replace them, or give this run another directory")
        for p in old:
            shutil.rmtree(p) if p.is_dir() else p.unlink()
        info = {"pid": os.getpid(), "host": socket.gethostname(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
        yield out_dir
    finally:
        os.close(fd)  # releases the lock


def record_job(out_dir: Path, job: dict) -> None:
    """Write ``job`` as ``out_dir/job.json``, atomically (call it holding the
    directory: ``claim``)."""
    from research.episode.metrics import write_json_atomic

    write_json_atomic(Path(out_dir) / JOB, job)


def read_job(run_dir: Path) -> dict | None:
    """The run's ``job.json``; None when it has none or it is unreadable."""
    try:
        job = json.loads((Path(run_dir) / JOB).read_text())
    except (OSError, ValueError):
        return None
    return job if isinstance(job, dict) else None
