"""``python -m research.ablation SWEEP_DIR [SWEEP_DIR ...] [--out FILE]``: the
tables of docs/ablation.md from sweeps of ``experiment=ablation`` (or
``ablation_scenarios``), one row per variant (conf/variant/). Several sweep
directories are read as one (the variants run in two sweeps, say); a
variant that several of them hold is read from the first only, so a rerun
listed first replaces the older rows.

Per family (or scenario) and variant: the success rate with its Wilson 95 %
interval, the episodes with a collision, and the median ``time_ratio`` and
``path_length_ratio`` of the episodes that reached the goal with their
quartiles. In a scene of several robots (``antipodal``) success is the share
of robots that reached their goals (``team.success_rate``), an episode with
a robot-robot contact counts as a collision, and the ratios are robot 0's.
Then one table of every family pooled: success, collisions and the median
of the per-family medians.

The jobs come from ``research.aggregate.collect``: every planned job is
counted; one that is not complete is listed under the tables and makes the
command exit 1, as ``research.aggregate`` does.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from research.aggregate import collect, exit_code, status_lines
from research.analysis.stats import wilson
from research.episode.metrics import write_text_atomic

VARIANT = "variant"


def _quartiles(values: pd.Series) -> tuple[float, float, float]:
    v = values.dropna().to_numpy(dtype=float)
    if v.size == 0:
        return math.nan, math.nan, math.nan
    q1, q2, q3 = np.percentile(v, [25, 50, 75])
    return float(q1), float(q2), float(q3)


def summarise(table: pd.DataFrame) -> pd.DataFrame:
    """One row per (family, variant) of the complete episodes of ``table``
    (``research.analysis.episodes.episode_table``)."""
    done = table[table["status"] == "complete"].copy()
    if VARIANT not in done.columns:
        done[VARIANT] = done["planner"]
    if "scenario" in done.columns and done["family"].isna().any():
        done["family"] = done["family"].fillna(done["scenario"])
    rows = []
    for (family, variant), g in done.groupby(["family", VARIANT], sort=True):
        team = "team.success_rate" in g.columns and g["team.success_rate"].notna().any()
        n = len(g)
        if team:
            robots = g["team.success_rate"].astype(float)
            successes = float(robots.sum())
            rate = successes / n
            # Wilson over the robots: each episode's robots are not independent; the
            # interval is the episodes' (k rounded), as docs/ablation.md says
            low, high = wilson(int(round(successes)), n)
            contacts = g["team.robot_collisions"].fillna(0) if "team.robot_collisions" in g else 0
            collided = (g["outcome"] == "collision") | (contacts > 0)
        else:
            k = int(g["reached"].astype(bool).sum())
            rate = k / n
            low, high = wilson(k, n)
            collided = g["outcome"] == "collision"
        reached = g[g["reached"].astype(bool)]
        t = _quartiles(reached["time_ratio"]) if "time_ratio" in g else (math.nan,) * 3
        p = _quartiles(reached["path_length_ratio"]) if "path_length_ratio" in g else (math.nan,) * 3
        rows.append({"family": family, VARIANT: variant, "planner": str(g["planner"].iloc[0]), "n": n,
                     "outcome": str(g["outcome"].iloc[0]) if n == 1 else None,
                     "success": rate, "success_low": low, "success_high": high,
                     "collisions": int(collided.sum()), "time_q1": t[0], "time_median": t[1], "time_q3": t[2],
                     "path_q1": p[0], "path_median": p[1], "path_q3": p[2]})
    return pd.DataFrame(rows)


def _pct(x: float) -> str:
    return "–" if math.isnan(x) else f"{100 * x:.0f}%"


def _ratio(q1: float, q2: float, q3: float) -> str:
    return "–" if math.isnan(q2) else f"{q2:.2f} ({q1:.2f}–{q3:.2f})"


def one_run_pivot(summary: pd.DataFrame, variants: list[str]) -> str:
    """Scenes of one run each (the paper's scenarios): variants x scenes,
    each cell the time ratio (path ratio) when reached, else the outcome."""
    scenes = sorted(summary["family"].unique())
    by = {(r["family"], r[VARIANT]): r for _, r in summary.iterrows()}
    out = ["| variant | " + " | ".join(scenes) + " |", "|---|" + "---|" * len(scenes)]
    for v in variants:
        cells = []
        for scene in scenes:
            r = by.get((scene, v))
            if r is None:
                cells.append("")
            elif r["outcome"] == "reached":
                cells.append(f"{r['time_median']:.2f} ({r['path_median']:.2f})")
            else:
                cells.append(f"{r['outcome']}")
        out.append(f"| {v} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def to_markdown(summary: pd.DataFrame, order: list[str] | None = None) -> str:
    """The per-family tables, then the pooled one; variants in ``order``
    (the sweep's), else sorted. Scenes of one run each (the paper's
    scenarios) give one pivot instead (``one_run_pivot``)."""
    variants = order or sorted(summary[VARIANT].unique())
    if (summary["n"] == 1).all():
        return ("Each cell: time ratio (path ratio) of the one run, or its outcome when it did not reach.\n\n"
                + one_run_pivot(summary, variants))
    out = []
    for family, g in summary.groupby("family", sort=True):
        out += [f"### {family}", "", "| variant | success (95 % CI) | collisions | time ratio, median (IQR) | "
                "path ratio, median (IQR) | n |", "|---|---|---|---|---|---|"]
        by = {r[VARIANT]: r for _, r in g.iterrows()}
        for v in variants:
            if v not in by:
                continue
            r = by[v]
            out.append(f"| {v} | {_pct(r['success'])} ({_pct(r['success_low'])}–{_pct(r['success_high'])}) | "
                       f"{r['collisions']} | {_ratio(r['time_q1'], r['time_median'], r['time_q3'])} | "
                       f"{_ratio(r['path_q1'], r['path_median'], r['path_q3'])} | {r['n']} |")
        out.append("")
    out += ["### every family", "", "| variant | lowest success | families at >= 98 % | collisions | "
            "median of the families' median time ratios | highest family median |", "|---|---|---|---|---|---|"]
    for v in variants:
        g = summary[summary[VARIANT] == v]
        if g.empty:
            continue
        medians = g["time_median"].dropna()
        out.append(f"| {v} | {_pct(g['success'].min())} | {int((g['success'] >= 0.98).sum())} of {len(g)} | "
                   f"{int(g['collisions'].sum())} | {medians.median():.2f} | {medians.max():.2f} |")
    return "\n".join(out) + "\n"


def sweep_order(statuses) -> list[str]:
    """The variants in the order the sweep planned them."""
    seen: list[str] = []
    for s in statuses:
        for o in s.overrides or ():
            if o.startswith(f"{VARIANT}="):
                v = o.split("=", 1)[1]
                if v not in seen:
                    seen.append(v)
    return seen


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m research.ablation", description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dirs", type=Path, nargs="+", metavar="SWEEP_DIR")
    parser.add_argument("--out", type=Path, default=None,
                        help="the markdown file (default: ablation.md in the first SWEEP_DIR)")
    args = parser.parse_args(argv)
    sweeps = []
    for root in args.sweep_dirs:
        if not root.is_dir():
            print(f"error: {root} is not a directory", file=sys.stderr)
            return 2
        sweep = collect(root)
        if not sweep.statuses:
            print(f"error: no runs under {root}", file=sys.stderr)
            return 2
        sweeps.append(sweep)
    tables, taken = [], []
    for s in sweeps:
        table, held = s.episodes(), sweep_order(s.statuses)
        again = [v for v in held if v in taken]
        if again:
            print(f"{s.root.name}: {', '.join(again)} read from an earlier directory only", file=sys.stderr)
            table = table[~table[VARIANT].isin(again)]
        taken += [v for v in held if v not in taken]
        tables.append(table)
    summary = summarise(pd.concat(tables, ignore_index=True))
    text = to_markdown(summary, taken)
    problems = [f"{s.root.name}: {line}" for s in sweeps if s.incomplete for line in status_lines(s)]
    if problems:
        text += "\nNot in the tables:\n\n" + "\n".join(f"- {line}" for line in problems) + "\n"
    out = args.out or args.sweep_dirs[0] / "ablation.md"
    write_text_atomic(out, text)
    print(text, end="")
    print(f"-> {out}")
    return max(exit_code(s) for s in sweeps)


if __name__ == "__main__":
    sys.exit(main())
