"""Where a figure comes from, written into its PNG as text chunks.

A stamp names the code that drew a figure and the logs it was drawn from:

- ``Source-Commit``: ``git rev-parse HEAD`` of this repository, with
  ``+dirty`` when the tree has changes ("unknown" without git);
- ``Source-Code``: the sha256 of the source of every module of this
  repository the drawing process had loaded (paper_figures and the parts of
  research it reads logs with): unlike the commit, it tells a dirty tree's
  code from another's;
- ``Source-Logs``: the sha256 of ``Source-Log-List``, one line per log the
  figure read, ``<sha256 of its data>  <path under the runs root>``;
- ``Source-Matplotlib``: the matplotlib that rendered it.

A log's digest is of its data (``log_digest``), not of its bytes: two runs
of one config and seed give the same digest wherever and however they were
launched. ``python -m paper_figures --check`` compares pixels; the stamp
only explains a difference ("drawn by other code", "drawn from other logs").
"""

from __future__ import annotations

import dataclasses
import hashlib
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
from omegaconf import OmegaConf
from PIL import Image  # Pillow: matplotlib's own PNG dependency

from research.log.reader import RunLog

ROOT = Path(__file__).resolve().parents[1]  # the repository this package is in
PACKAGES = ("paper_figures", "research")  # whose loaded modules make up the code digest

KEYS = {"commit": "Source-Commit", "code": "Source-Code", "logs": "Source-Logs",
        "log_list": "Source-Log-List", "matplotlib": "Source-Matplotlib"}

# Not the run's data: the log's path, and the recording id, which is a hash
# of the config text (research.log.writer.recording_id_for)
NOT_DATA = ("path", "recording_id")
# Keys of the logged config that say where and whether a run was written,
# not what ran (research.run: "output_dir is where, not what")
LAUNCH_KEYS = ("output_dir", "overwrite")


# --------------------------------------------------------------------------
# digests
# --------------------------------------------------------------------------


def _feed(h, value) -> None:
    """Feed value to the hash h, unambiguously: arrays by dtype, shape and
    bytes, containers by length and items (dict keys sorted), the rest by repr."""
    if isinstance(value, np.ndarray):
        h.update(f"a{value.dtype.str}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        h.update(f"o{type(value).__name__}".encode())
        for f in dataclasses.fields(value):
            h.update(f.name.encode())
            _feed(h, getattr(value, f.name))
    elif isinstance(value, dict):
        h.update(f"d{len(value)}".encode())
        for k in sorted(value, key=repr):
            _feed(h, k)
            _feed(h, value[k])
    elif isinstance(value, (list, tuple)):
        h.update(f"l{len(value)}".encode())
        for v in value:
            _feed(h, v)
    else:
        h.update(f"v{value!r}".encode())


def log_digest(run: RunLog) -> str:
    """The sha256 of what a log holds: every field of the ``RunLog`` but its
    path and recording id, the config without ``LAUNCH_KEYS``."""
    h = hashlib.sha256()
    for f in dataclasses.fields(run):
        if f.name in NOT_DATA:
            continue
        value = getattr(run, f.name)
        if f.name == "config_yaml":
            config = OmegaConf.to_container(OmegaConf.create(value)) or {}
            value = {k: v for k, v in config.items() if k not in LAUNCH_KEYS}
        h.update(f.name.encode())
        _feed(h, value)
    return h.hexdigest()


def code_digest() -> str:
    """The sha256 of the source of every module of ``PACKAGES`` loaded in this
    process, by path under the repository."""
    h = hashlib.sha256()
    files = set()
    for module in list(sys.modules.values()):
        file = getattr(module, "__file__", None)
        if not file:
            continue
        path = Path(file).resolve()
        if path.suffix == ".py" and path.is_relative_to(ROOT) and path.relative_to(ROOT).parts[0] in PACKAGES:
            files.add(path)
    for path in sorted(files):
        h.update(f"{path.relative_to(ROOT).as_posix()}\n".encode())
        h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


_COMMIT: list[str] = []  # one git call per process


def commit() -> str:
    """HEAD of this repository, "+dirty" when ``git status`` lists changes;
    "unknown" where git or the repository is not there."""
    if not _COMMIT:
        try:
            head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True,
                                  timeout=30, check=True).stdout.strip()
            status = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain"], capture_output=True,
                                    text=True, timeout=30, check=True).stdout
            _COMMIT.append(head + ("+dirty" if status.strip() else ""))
        except (OSError, subprocess.SubprocessError):
            _COMMIT.append("unknown")
    return _COMMIT[0]


# --------------------------------------------------------------------------
# the stamp
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Stamp:
    """The source of one figure. logs: path under the runs root -> digest of
    the log's data ("unreadable" for a log that could not be read)."""

    commit: str
    code: str
    logs: dict[str, str]
    matplotlib: str

    @property
    def log_list(self) -> str:
        return "\n".join(f"{digest}  {path}" for path, digest in sorted(self.logs.items()))

    @property
    def logs_digest(self) -> str:
        return hashlib.sha256(self.log_list.encode()).hexdigest()

    def png_text(self) -> dict[str, str]:
        """The PNG text chunks: savefig(..., metadata=stamp.png_text())."""
        return {KEYS["commit"]: self.commit, KEYS["code"]: self.code, KEYS["logs"]: self.logs_digest,
                KEYS["log_list"]: self.log_list, KEYS["matplotlib"]: self.matplotlib}


def make_stamp(logs: dict[str, str]) -> Stamp:
    """The stamp of a figure drawn now, in this process, from logs."""
    return Stamp(commit(), code_digest(), dict(logs), matplotlib.__version__)


def read_stamp(png: Path) -> Stamp | None:
    """The stamp in a PNG file, None when it has none."""
    with Image.open(png) as image:
        text = dict(getattr(image, "text", {}) or {})
    if KEYS["commit"] not in text:
        return None
    logs = {}
    for line in text.get(KEYS["log_list"], "").splitlines():
        digest, _, path = line.partition("  ")
        if path:
            logs[path] = digest
    return Stamp(text[KEYS["commit"]], text.get(KEYS["code"], ""), logs, text.get(KEYS["matplotlib"], ""))
