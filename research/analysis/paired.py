"""Planners compared pairwise on the same episodes.

Every planner of a benchmark runs the same scenes with the same seeds, so
two planners are compared on pairs of episodes (same family, scenario and
seed), which removes the scene-to-scene spread that unpaired rates carry:

- success: McNemar's exact test on the discordant pairs (one planner reached
  the goal, the other did not); the effect is the difference of the two
  success rates on the paired episodes;
- time: the exact sign test on the pairs where both reached the goal (which
  of the two got there first; equal times left out); the effect is the
  median of the paired differences of time to goal [s], a minus b, with its
  paired bootstrap 95 % interval.

Each (group, metric) is one family of tests (every pair of planners on one
family, or on all families pooled) and its p-values are adjusted with Holm's
method; a difference is significant when the adjusted p is below ``ALPHA``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd

from research.analysis.stats import holm, mcnemar, paired_bootstrap_median, sign_test
from research.episode.completeness import COMPLETE

ALPHA = 0.05  # the family-wise error rate of each table of comparisons
ALL = "all"  # the group of every family pooled
PAIR_KEY = ("family", "scenario", "seed")  # what makes two episodes the same problem
COLUMNS = ("group", "metric", "a", "b", "pairs", "a_better", "b_better", "effect", "effect_lo", "effect_hi",
           "p", "p_holm", "significant")


def _by_scene(frame: pd.DataFrame) -> pd.DataFrame | None:
    """One planner's complete episodes indexed by PAIR_KEY; None when a
    scene occurs twice (a sweep over gains or settings: no unique pairing)."""
    indexed = frame.set_index(list(PAIR_KEY))
    return None if indexed.index.has_duplicates else indexed


def compare_pair(a: pd.DataFrame, b: pd.DataFrame, seed: int, key: tuple) -> list[dict]:
    """The success and time comparison of planner episodes ``a`` and ``b``
    (indexed by PAIR_KEY), before the Holm adjustment."""
    both = a.index.intersection(b.index)
    ra = a.loc[both, "reached"].astype(bool).to_numpy()
    rb = b.loc[both, "reached"].astype(bool).to_numpy()
    a_only, b_only = int(np.sum(ra & ~rb)), int(np.sum(rb & ~ra))
    n = int(len(both))
    rows = [{"metric": "success", "pairs": n, "a_better": a_only, "b_better": b_only,
             "effect": (a_only - b_only) / n if n else math.nan, "effect_lo": math.nan, "effect_hi": math.nan,
             "p": mcnemar(a_only, b_only)}]
    arrived = both[ra & rb]
    ta = pd.to_numeric(a.loc[arrived, "time_to_goal"], errors="coerce").to_numpy(dtype=float)
    tb = pd.to_numeric(b.loc[arrived, "time_to_goal"], errors="coerce").to_numpy(dtype=float)
    faster, slower = int(np.sum(ta < tb)), int(np.sum(ta > tb))
    effect, lo, hi = paired_bootstrap_median(ta, tb, seed, *key, "time")
    rows.append({"metric": "time", "pairs": int(len(arrived)), "a_better": faster, "b_better": slower,
                 "effect": effect, "effect_lo": lo, "effect_hi": hi, "p": sign_test(faster, slower)})
    return rows


def comparisons(episodes: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """Every pair of planners on every family and on all pooled, with Holm's
    adjustment per (group, metric): a table of COLUMNS."""
    need = {*PAIR_KEY, "planner", "status", "reached", "time_to_goal"}
    if episodes.empty or not need <= set(episodes.columns):
        return pd.DataFrame(columns=list(COLUMNS))
    complete = episodes[episodes["status"] == COMPLETE].dropna(subset=list(PAIR_KEY) + ["planner"])
    groups = [(fam, frame) for fam, frame in complete.groupby("family", sort=True)]
    if len(groups) > 1:
        groups.append((ALL, complete))
    rows = []
    for group, frame in groups:
        planners = {p: _by_scene(f) for p, f in frame.groupby("planner", sort=True)}
        for pa, pb in itertools.combinations(sorted(planners), 2):
            a, b = planners[pa], planners[pb]
            if a is None or b is None:
                continue
            for r in compare_pair(a, b, seed, (group, pa, pb)):
                rows.append({"group": group, "a": pa, "b": pb, **r})
    table = pd.DataFrame.from_records(rows, columns=[c for c in COLUMNS if c not in ("p_holm", "significant")])
    table["p_holm"] = np.nan
    for _, index in table.groupby(["group", "metric"]).groups.items():
        table.loc[index, "p_holm"] = holm(table.loc[index, "p"].tolist())
    table["significant"] = table["p_holm"] < ALPHA
    return table[list(COLUMNS)]


def tied_with_best(groups: pd.DataFrame, compared: pd.DataFrame) -> set[tuple[str, str]]:
    """(family, planner) pairs whose success rate is the family's highest or
    not significantly below it (Holm-adjusted McNemar against each planner
    with the highest rate): the cells a table prints in bold."""
    marked = set()
    success = compared[compared["metric"] == "success"] if len(compared) else compared
    for family, rows in groups.groupby("family"):
        rows = rows[rows["runs"] > 0]
        if rows.empty:
            continue
        top = rows["success_rate"].max()
        best = set(rows.loc[rows["success_rate"] == top, "planner"])
        for planner in rows["planner"]:
            if planner in best:
                marked.add((family, planner))
                continue
            against = success[(success["group"] == family)
                              & (((success["a"] == planner) & success["b"].isin(best))
                                 | ((success["b"] == planner) & success["a"].isin(best)))]
            if len(against) and not against["significant"].any():
                marked.add((family, planner))
    return marked
