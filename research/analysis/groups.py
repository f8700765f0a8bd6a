"""The tidy episode table -> one row per (family, planner), every rate with
its Wilson interval and every median or mean with a seeded bootstrap one.

Only complete episodes enter a statistic; the others are counted in the
group's ``incomplete`` column. Column names follow CrowdNav (Chen et al.
2019) and the BARN challenge where they mean the same thing:

- ``runs``: complete episodes; ``incomplete``: the group's planned jobs that
  are not complete (incomplete, failed or never started);
- ``success_rate``, ``collision_rate``, ``timeout_rate``, ``stuck_rate``:
  the fraction of complete episodes with that outcome (success = the goal
  reached), each with ``_lo`` and ``_hi``, its Wilson 95 % interval;
- ``nav_time``: CrowdNav's navigation time, the mean time to goal of the
  successful episodes [s]; ``nav_time_median`` with a bootstrap interval;
- per STATS entry: its statistic (median or mean) over the episodes it names
  (every complete one, or the successful ones), ``_lo``/``_hi`` its
  bootstrap 95 % interval, ``_n`` how many episodes it summarises, and for
  the ratios the quartiles ``_q25``/``_q75``;
- ``min_clearance_min`` [m], the smallest over the group (negative:
  contact); ``step_compute_us_median`` [us] (wall clock, not a result).

The bootstrap draws come from ``research.analysis.stats.generator(seed,
family, planner, column)``: a table is reproduced exactly from its seed.
A metric absent from every episode (a sweep written before it existed)
gives NaN columns, never an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from research.analysis.stats import bootstrap_mean, bootstrap_median, wilson
from research.episode.completeness import COMPLETE

OUTCOME_RATES = {"reached": "success_rate", "collision": "collision_rate",
                 "timeout": "timeout_rate", "stuck": "stuck_rate"}  # outcome -> CrowdNav's column
GROUP = ("family", "planner")


@dataclass(frozen=True)
class Stat:
    """One summary column: ``how`` ("median" or "mean") of the tidy table's
    ``source`` over the complete episodes (``over="all"``) or the successful
    ones (``over="reached"``); ``quartiles`` adds q25 and q75."""

    name: str
    source: str
    how: str
    over: str
    quartiles: bool = False
    unit: str = ""


STATS = (
    # Distance from the physical limit: of the successful episodes only (a
    # failed episode has no time to goal); SPL and SCT below count failures.
    Stat("path_length_ratio_median", "path_length_ratio", "median", "reached", True),
    Stat("time_ratio_median", "time_ratio", "median", "reached", True),
    Stat("nav_time_median", "time_to_goal", "median", "reached", unit="s"),
    # Success weighted by path length and by time, and the BARN score: means
    # over every episode, a failure counting 0 (Anderson et al. 2018;
    # Yokoyama et al. 2021; the BARN challenge).
    Stat("spl", "spl", "mean", "all"),
    Stat("sct", "sct", "mean", "all"),
    Stat("barn_score", "barn_score", "mean", "all"),
    # Smoothness, of the successful episodes: a stuck robot's jitter is not a path.
    Stat("jerk_rms_median", "jerk_rms", "median", "reached", unit="m/s^3"),
    Stat("curvature_mean_median", "curvature_mean", "median", "reached", unit="1/m"),
    Stat("heading_change_median", "heading_change", "median", "reached", unit="rad"),
    # Safety and hesitation, over every episode.
    Stat("time_stopped_mean", "time_stopped", "mean", "all", unit="s"),
    Stat("min_ttc_median", "min_ttc", "median", "all", unit="s"),
    Stat("discomfort_time_mean", "discomfort_time", "mean", "all", unit="s"),
    Stat("min_clearance_median", "min_clearance", "median", "all", unit="m"),
    Stat("mode_switches_mean", "mode_switches", "mean", "all"),
)
_BOOTSTRAP = {"median": bootstrap_median, "mean": bootstrap_mean}


def _values(frame: pd.DataFrame, column: str) -> np.ndarray:
    if column not in frame.columns:
        return np.zeros(0)
    return pd.to_numeric(frame[column], errors="coerce").dropna().to_numpy(dtype=float)


def summarise(group: pd.DataFrame, key: tuple, seed: int) -> dict:
    """The summary columns of one group's complete episodes."""
    n = len(group)
    row: dict = {"runs": n}
    outcomes = group["outcome"] if "outcome" in group.columns else pd.Series([], dtype=object)
    for outcome, name in OUTCOME_RATES.items():
        k = int((outcomes == outcome).sum())
        row[name] = k / n if n else math.nan
        row[f"{name}_lo"], row[f"{name}_hi"] = wilson(k, n)
    reached = group[outcomes == "reached"] if n else group
    times = _values(reached, "time_to_goal")
    row["nav_time"] = float(times.mean()) if times.size else math.nan
    for stat in STATS:
        x = _values(reached if stat.over == "reached" else group, stat.source)
        row[stat.name] = float(np.median(x) if stat.how == "median" else np.mean(x)) if x.size else math.nan
        row[f"{stat.name}_lo"], row[f"{stat.name}_hi"] = _BOOTSTRAP[stat.how](x, seed, *key, stat.name)
        row[f"{stat.name}_n"] = int(x.size)
        if stat.quartiles:
            q25, q75 = np.quantile(x, [0.25, 0.75]) if x.size else (math.nan, math.nan)
            row[f"{stat.name.removesuffix('_median')}_q25"], row[f"{stat.name.removesuffix('_median')}_q75"] = (
                float(q25), float(q75))
    clear = _values(group, "min_clearance")
    row["min_clearance_min"] = float(clear.min()) if clear.size else math.nan
    us = _values(group, "step_compute_us")
    row["step_compute_us_median"] = float(np.median(us)) if us.size else math.nan
    return row


def group_table(episodes: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """One row per (family, planner) of the tidy table ``episodes``
    (``research.analysis.episodes.episode_table``), sorted. A group none
    of whose jobs is complete still gets its row, with no runs, when the
    table knows its family and planner."""
    known = episodes.dropna(subset=[c for c in GROUP if c in episodes.columns]) if len(episodes) else episodes
    if known.empty or not all(c in known.columns for c in GROUP):
        return pd.DataFrame(columns=[*GROUP, "runs", "incomplete"])
    rows = []
    for key, group in known.groupby(list(GROUP), sort=True):
        complete = group[group["status"] == COMPLETE]
        rows.append({**dict(zip(GROUP, key)), **summarise(complete, key, seed),
                     "incomplete": int((group["status"] != COMPLETE).sum())})
    return pd.DataFrame.from_records(rows)
