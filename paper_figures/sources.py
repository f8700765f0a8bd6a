"""Finding and reading the logs a figure needs, through ``research.log.reader`` only.

A log that is missing or unreadable is never silently dropped: ``Runs``
returns a note for it ("missing: paper_5_1/iapf_sa (no log)"), the figure
draws the note, and ``python -m paper_figures`` prints it. ``load_run``'s
``LogError`` (a truncated or unfinished file) is caught here and reported as
a warning naming the path.

``Runs`` also notes which logs each figure read: a function decorated with
``drawn`` gives each ``Made`` it returns the logs loaded while it ran, by
path and digest (``paper_figures.stamp``), for the figure's stamp.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from paper_figures.stamp import log_digest
from research.log.reader import LogError, RunLog, find_runs, load_run, metrics_from_log

LOG_NAME = "episode.rrd"


@dataclass
class Made:
    """A rendered figure, what it had to leave out, and the logs it read
    (path under the runs root -> digest; None until ``drawn`` sets it)."""

    name: str
    fig: Figure
    notes: list[str] = field(default_factory=list)
    logs: dict[str, str] | None = None


@dataclass
class Skipped:
    """A figure that could not be drawn at all, and why."""

    name: str
    reason: str


class Runs:
    """The runs/ tree: runs/<experiment>/<planner>/seed_<s>/episode.rrd and
    runs/gallery/<scenario>/<planner>/episode.rrd. Logs are read once."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)
        self._cache: dict[Path, RunLog | LogError] = {}
        self._digests: dict[Path, str] = {}
        self._reading: list[dict[str, str]] = []  # the open ``reading`` scopes
        self.problems: list[str] = []  # every unreadable log, for the final report

    def load(self, path: Path) -> RunLog | None:
        """The run at path, or None after a warning if it cannot be read."""
        path = Path(path)
        if path not in self._cache:
            try:
                self._cache[path] = load_run(path)
            except LogError as e:
                self._cache[path] = e
                message = f"unreadable log {path}: {e.reason}"
                warnings.warn(message, stacklevel=2)
                self.problems.append(message)
        found = self._cache[path]
        if self._reading:
            if path not in self._digests:
                self._digests[path] = "unreadable" if isinstance(found, LogError) else log_digest(found)
            name = path.relative_to(self.root).as_posix() if path.is_relative_to(self.root) else str(path)
            for scope in self._reading:
                scope[name] = self._digests[path]
        return None if isinstance(found, LogError) else found

    @contextmanager
    def reading(self) -> Iterator[dict[str, str]]:
        """Every log loaded inside the block (cached or not): path under the
        root -> digest of its data."""
        scope: dict[str, str] = {}
        self._reading.append(scope)
        try:
            yield scope
        finally:
            self._reading.pop()  # scopes nest: this one is the last open

    def _folder_runs(self, folder: Path, what: str) -> tuple[list[RunLog], str | None]:
        paths = find_runs(folder) if folder.is_dir() else []
        runs = [r for r in (self.load(p) for p in paths) if r is not None]
        runs.sort(key=lambda r: r.seed)
        if runs:
            bad = len(paths) - len(runs)
            return runs, (f"{what}: {bad} of {len(paths)} logs unreadable, left out" if bad else None)
        if paths:
            return [], f"missing: {what} (unreadable log)"
        if folder.is_dir() and any(folder.rglob(LOG_NAME + ".partial")):
            return [], f"missing: {what} (run unfinished, only a .partial log)"
        return [], f"missing: {what} (no log)"

    def experiment(self, experiment: str, planner: str) -> tuple[list[RunLog], str | None]:
        """Every readable seed of runs/<experiment>/<planner>/, by seed, and a
        note (None when nothing is missing)."""
        return self._folder_runs(self.root / experiment / planner, f"{experiment}/{planner}")

    def gallery(self, scenario: str, planner: str) -> tuple[RunLog | None, str | None]:
        """runs/gallery/<scenario>/<planner>/episode.rrd, or None and a note."""
        runs, note = self._folder_runs(self.root / "gallery" / scenario / planner, f"{scenario}/{planner}")
        return (runs[0] if runs else None), note


def drawn(make: Callable) -> Callable:
    """Decorates a figure function ``(runs, ...) -> Made | Skipped | list``:
    each ``Made`` it returns without logs gets the logs it read."""

    @functools.wraps(make)
    def wrapper(runs: Runs, *args, **kwargs):
        with runs.reading() as read:
            result = make(runs, *args, **kwargs)
        for made in result if isinstance(result, list) else [result]:
            if isinstance(made, Made) and made.logs is None:
                made.logs = dict(read)
        return result

    return wrapper


# --------------------------------------------------------------------------
# small facts about runs
# --------------------------------------------------------------------------


def metrics(run: RunLog) -> dict:
    """The run's metrics from its log; no figure draws min_ttc or
    discomfort_time, which would load the compiled collision-time kernel."""
    return metrics_from_log(run, obstacle_metrics=False)


def time_ran(run: RunLog) -> float:
    """Time to goal if reached, else the time the episode ran [s]."""
    return float(run.times[-1])


def same_episode(runs: list[RunLog]) -> bool:
    """True when every run has the same trajectory (a deterministic planner
    over several seeds)."""
    return all(r.positions.shape == runs[0].positions.shape and np.array_equal(r.positions, runs[0].positions)
               for r in runs[1:])


def representative(runs: list[RunLog]) -> RunLog:
    """The run of median time to goal among the runs that reached it (the
    lower median for an even count), or of median run time if none did."""
    reached = [r for r in runs if r.outcome == "reached"] or runs
    ordered = sorted(reached, key=lambda r: (time_ran(r), r.seed))
    return ordered[(len(ordered) - 1) // 2]


def moving_obstacles(run: RunLog) -> np.ndarray:
    """Indices of the obstacles that move during the run."""
    p = run.obstacle_positions
    return np.flatnonzero(np.linalg.norm(p[-1] - p[0], axis=1) > 1e-6)


def first_event(run: RunLog, arrow: str) -> tuple[int, str] | None:
    """The first event whose text contains arrow (e.g. "-> mvvo")."""
    for step, text in run.events:
        if arrow in text:
            return step, text
    return None


def outcome_text(run: RunLog) -> str:
    t = time_ran(run)
    if run.outcome == "reached":
        return f"reached in {t:.1f} s"
    return f"{run.outcome} after {t:.1f} s"
