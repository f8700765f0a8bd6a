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
# What a finished or interrupted run leaves: its results and their temporary
# forms. Hydra's own files (.hydra/, the job's .log) describe the job, not a result.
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
