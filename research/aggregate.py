"""``python -m research.aggregate SWEEP_DIR [--out DIR]``: a sweep directory
-> one table per planner and scenario family, as CSV and markdown, with plots.

Every planned job of the sweep (its ``plan.json``; without one, every run
directory under SWEEP_DIR) is complete, incomplete, failed or never started
(``research.sweep.progress.sweep_status``; the definition of complete is
``research.episode.completeness``'s, the one ``research.summary`` uses).
Only complete runs enter the rates; the others are counted in their group's
``incomplete`` column and listed with their job number, overrides and reason,
never dropped silently. The command exits 1 when a job is incomplete or
never started (the tables do not describe the whole sweep), 0 when every
job is complete or failed (failed jobs are named with their error).

Per (family, planner), over the complete runs:
- runs, and the rates of each outcome (reached = success, collision,
  timeout, stuck) [fraction of complete runs];
- path_length_ratio and time_ratio (path length / the optimal-path lower
  bound; time to goal / the bound's time at max_speed): median and
  interquartile range [q25, q75], over the runs that reached the goal and
  have a bound;
- min_clearance: the smallest over all runs and the median of the per-run
  minima [m] (negative = contact);
- mode_switches: mean per run; step_compute_us: median of the per-run medians
  [us] (wall clock of the machine that ran the sweep).

Outputs (default ``SWEEP_DIR/aggregate/``): ``table.csv`` (one row per group,
machine-readable), ``table.md`` (the same, rounded, plus the incomplete
runs), ``pivot.md`` (planners x families: success rate and median time
ratio, with the collision rate where it is not 0), ``outcomes.png`` (outcome rates per planner, one panel per family) and
``ratios.png`` (distributions of path_length_ratio and time_ratio). The
family of a run is its scenario name without the ``_<seed>`` suffix
(``crowd_17`` -> ``crowd``); hand-made scenarios are their own family.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import re
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from research.episode.completeness import COMPLETE, FAILED, INCOMPLETE, NEVER_STARTED, RunStatus
from research.episode.metrics import write_text_atomic
from research.episode.simulate import OUTCOMES
from research.sweep.progress import sweep_status

DEFAULT_OUT = "aggregate"


def family_of(scenario: str) -> str:
    """'crossing_17' -> 'crossing'; hand-made scenario names stay as they are."""
    return re.sub(r"_\d+$", "", scenario)


@dataclass(frozen=True)
class Incomplete:
    """A job or run directory that is not complete: its ``status``
    (incomplete, failed, never started), why, and whose it is when known."""

    path: Path | None
    reason: str
    family: str | None = None
    planner: str | None = None
    status: str = INCOMPLETE
    num: int | None = None
    overrides: tuple[str, ...] = ()


@dataclass
class Sweep:
    root: Path
    runs: list[dict] = field(default_factory=list)  # complete metrics.json contents
    incomplete: list[Incomplete] = field(default_factory=list)  # every job or run that is not complete
    planned: int | None = None  # the plan's number of jobs; None without a plan

    def counts(self) -> dict[str, int]:
        counts = {COMPLETE: len(self.runs), INCOMPLETE: 0, FAILED: 0, NEVER_STARTED: 0}
        for i in self.incomplete:
            counts[i.status] += 1
        return counts


def identity(status: RunStatus) -> tuple[str | None, str | None]:
    """(family, planner) of a run: from its metrics, else its job.json, else
    its job's ``family=``/``scenario=`` and ``planner=`` overrides."""
    m = status.metrics or {}
    if m.get("scenario") and m.get("planner"):
        return family_of(str(m["scenario"])), str(m["planner"])
    job = status.job or {}
    if job.get("scenario") and job.get("planner"):
        return family_of(str(job["scenario"])), str(job["planner"])
    given = dict(o.lstrip("+").split("=", 1) for o in status.overrides if "=" in o)
    family = given.get("family") or given.get("scenario")
    return family, given.get("planner")


def collect(root: Path) -> Sweep:
    """Every planned job (or run directory) under ``root``, complete or not."""
    root = Path(root)
    plan, statuses = sweep_status(root)
    sweep = Sweep(root, planned=None if plan is None else len(plan))
    for s in statuses:
        if s.status == COMPLETE:
            sweep.runs.append({**s.metrics, "_dir": s.path})
        else:
            sweep.incomplete.append(Incomplete(s.path, s.reason, *identity(s), s.status, s.num, s.overrides))
    return sweep


def status_lines(sweep: Sweep) -> list[str]:
    """The count of each status, then every job that is not complete, by
    status: its directory (or job number) and overrides, and why. Printed
    alike by research.aggregate and research.summary."""
    c = sweep.counts()
    of = f"of {sweep.planned} planned job(s)" if sweep.planned is not None else "run directories (no plan.json)"
    lines = [f"{of}: {c[COMPLETE]} complete, {c[INCOMPLETE]} incomplete, {c[FAILED]} failed, "
             f"{c[NEVER_STARTED]} never started"]
    heads = {INCOMPLETE: "incomplete run(s), not in the rates above", FAILED: "failed job(s)",
             NEVER_STARTED: "job(s) never started"}
    for state, head in heads.items():
        these = [i for i in sweep.incomplete if i.status == state]
        if not these:
            continue
        lines += ["", f"{len(these)} {head}:"]
        for i in these:
            if i.path is not None:
                where = f"`{i.path.relative_to(sweep.root) if i.path.is_relative_to(sweep.root) else i.path}`"
            else:
                where = f"job #{i.num}"
            job = f" (job #{i.num}: {' '.join(i.overrides)})" if i.num is not None and i.path is not None else (
                f" ({' '.join(i.overrides)})" if i.overrides else "")
            lines.append(f"- {where}: {i.reason}{job}")
    return lines


def exit_code(sweep: Sweep) -> int:
    """1 when a job is incomplete or never started, else 0."""
    c = sweep.counts()
    return 1 if c[INCOMPLETE] or c[NEVER_STARTED] else 0


def _quantiles(values: list[float]) -> tuple[float, float, float]:
    """(median, q25, q75), NaN for no values."""
    if not values:
        return (math.nan,) * 3
    q25, med, q75 = np.quantile(np.asarray(values, float), [0.25, 0.5, 0.75])
    return float(med), float(q25), float(q75)


COLUMNS = (
    "family", "planner", "runs", "incomplete",
    *(f"{o}_rate" for o in OUTCOMES),
    "path_length_ratio_median", "path_length_ratio_q25", "path_length_ratio_q75", "path_length_ratio_n",
    "time_ratio_median", "time_ratio_q25", "time_ratio_q75",
    "min_clearance_min", "min_clearance_median", "mode_switches_mean", "step_compute_us_median",
)


def table(sweep: Sweep) -> list[dict]:
    """One row per (family, planner), sorted, with the COLUMNS."""
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for m in sweep.runs:
        groups[(family_of(m["scenario"]), m["planner"])].append(m)
    incomplete: dict[tuple[str, str], int] = defaultdict(int)
    for i in sweep.incomplete:
        if i.family is not None and i.planner is not None:
            incomplete[(i.family, i.planner)] += 1
            groups.setdefault((i.family, i.planner), [])
    rows = []
    for (fam, planner), ms in sorted(groups.items()):
        n = len(ms)
        row = {"family": fam, "planner": planner, "runs": n, "incomplete": incomplete[(fam, planner)]}
        for o in OUTCOMES:
            row[f"{o}_rate"] = sum(m["outcome"] == o for m in ms) / n if n else math.nan
        reached = [m for m in ms if m["reached"]]
        plr = [m["path_length_ratio"] for m in reached if m["path_length_ratio"] is not None]
        tr = [m["time_ratio"] for m in reached if m["time_ratio"] is not None]
        (row["path_length_ratio_median"], row["path_length_ratio_q25"], row["path_length_ratio_q75"]) = _quantiles(plr)
        row["path_length_ratio_n"] = len(plr)
        (row["time_ratio_median"], row["time_ratio_q25"], row["time_ratio_q75"]) = _quantiles(tr)
        clear = [m["min_clearance"] for m in ms if m["min_clearance"] is not None]
        row["min_clearance_min"] = min(clear) if clear else math.nan
        row["min_clearance_median"] = float(np.median(clear)) if clear else math.nan
        row["mode_switches_mean"] = float(np.mean([m["mode_switches"] for m in ms])) if ms else math.nan
        us = [m["step_compute_us"] for m in ms if m["step_compute_us"] is not None]
        row["step_compute_us_median"] = float(np.median(us)) if us else math.nan
        rows.append(row)
    return rows


def to_csv(rows: list[dict]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()})
    return out.getvalue()


def _pct(x: float) -> str:
    return "–" if math.isnan(x) else f"{100 * x:.0f}%"


def _num(x: float, digits: int = 2) -> str:
    return "–" if math.isnan(x) else f"{x:.{digits}f}"


def _spread(row: dict, key: str) -> str:
    if math.isnan(row[f"{key}_median"]):
        return "–"
    return f"{row[f'{key}_median']:.2f} [{row[f'{key}_q25']:.2f}, {row[f'{key}_q75']:.2f}]"


def to_markdown(rows: list[dict], sweep: Sweep) -> str:
    """The rounded table, then every incomplete run by path."""
    head = ("| family | planner | runs | success | collision | timeout | stuck | path ratio | time ratio "
            "| min clearance [m] (min / median) | mode switches | step [us] |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        runs = f"{r['runs']}" + (f" (+{r['incomplete']} incomplete)" if r["incomplete"] else "")
        lines.append(
            f"| {r['family']} | {r['planner']} | {runs} | {_pct(r['reached_rate'])} | {_pct(r['collision_rate'])} "
            f"| {_pct(r['timeout_rate'])} | {_pct(r['stuck_rate'])} | {_spread(r, 'path_length_ratio')} "
            f"| {_spread(r, 'time_ratio')} | {_num(r['min_clearance_min'])} / {_num(r['min_clearance_median'])} "
            f"| {_num(r['mode_switches_mean'], 1)} | {_num(r['step_compute_us_median'], 0)} |"
        )
    lines.append("")
    lines.append("Ratios: median [q25, q75] over the runs that reached the goal; 1 is the physical limit "
                 "(the shortest collision-free path, at max_speed).")
    lines += ["", *status_lines(sweep)]
    return "\n".join(lines) + "\n"


def to_pivot(rows: list[dict]) -> str:
    """The compact view: one row per planner, one column per family, each
    cell "success rate · median time ratio" (the README's table)."""
    families = sorted({r["family"] for r in rows})
    planners = sorted({r["planner"] for r in rows})
    by_key = {(r["family"], r["planner"]): r for r in rows}
    lines = ["| planner | " + " | ".join(families) + " |", "|---|" + "---|" * len(families)]
    for p in planners:
        cells = []
        for fam in families:
            r = by_key.get((fam, p))
            if r is None or not r["runs"]:
                cells.append("–")
                continue
            cell = f"{_pct(r['reached_rate'])} · {_num(r['time_ratio_median'])}"
            if r["collision_rate"] > 0:
                cell += f" ({_pct(r['collision_rate'])} coll.)"
            cells.append(cell)
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], sweep: Sweep, out: Path) -> list[Path]:
    """outcomes.png and ratios.png; the written paths."""
    from paper_figures.style import colour, label, plt, save

    written: list[Path] = []
    families = sorted({r["family"] for r in rows})
    planners = sorted({r["planner"] for r in rows})
    if not families:
        return written
    outcome_colour = {"reached": "#2ca02c", "collision": "#d62728", "timeout": "#ff7f0e", "stuck": "#7f7f7f"}
    fig, axes = plt.subplots(1, len(families), figsize=(2.6 * len(families) + 0.6, 3.0), sharey=True, squeeze=False)
    by_key = {(r["family"], r["planner"]): r for r in rows}
    for ax, fam in zip(axes[0], families):
        x = np.arange(len(planners))
        bottom = np.zeros(len(planners))
        for o in OUTCOMES:
            h = np.array([by_key.get((fam, p), {}).get(f"{o}_rate", 0.0) for p in planners])
            h = np.nan_to_num(h)
            ax.bar(x, h, bottom=bottom, color=outcome_colour[o], label=o, width=0.75)
            bottom += h
        ax.set_xticks(x, [label(p) for p in planners], rotation=60, ha="right")
        ax.set_title(fam)
        ax.set_ylim(0, 1)
    axes[0][0].set_ylabel("fraction of runs")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(OUTCOMES), bbox_to_anchor=(0.5, 1.08), frameon=False)
    fig.suptitle(f"Outcomes per planner and family ({len(sweep.runs)} runs)", y=1.14)
    written += [p for p in save(fig, out, "outcomes") if p.suffix == ".png"]

    fig, axes = plt.subplots(2, len(families), figsize=(2.6 * len(families) + 0.6, 5.4), sharey="row", squeeze=False)
    for col, fam in enumerate(families):
        for row_i, (key, name) in enumerate((("path_length_ratio", "path length / optimal"),
                                              ("time_ratio", "time / optimal time"))):
            ax = axes[row_i][col]
            data, colours, ticks = [], [], []
            for p in planners:
                vals = [m[key] for m in sweep.runs if family_of(m["scenario"]) == fam and m["planner"] == p
                        and m["reached"] and m[key] is not None]
                data.append(vals if vals else [math.nan])
                colours.append(colour(p))
                ticks.append(label(p))
            bp = ax.boxplot(data, patch_artist=True, widths=0.6, showfliers=True, flierprops={"markersize": 2})
            for patch, c in zip(bp["boxes"], colours):
                patch.set_facecolor(c)
                patch.set_alpha(0.6)
            ax.axhline(1.0, color="black", lw=0.8, ls="--")
            if row_i == 0:  # how many episodes each box summarises
                for x, vals in enumerate(data, start=1):
                    n = 0 if math.isnan(vals[0]) else len(vals)
                    ax.annotate(f"n={n}", (x, 1.0), xycoords=("data", "axes fraction"), ha="center",
                                va="bottom", fontsize=6, color="#444444", xytext=(0, 2), textcoords="offset points")
            ax.set_xticks(np.arange(1, len(planners) + 1), ticks if row_i == 1 else [""] * len(planners),
                          rotation=60, ha="right")
            if row_i == 0:
                ax.set_title(fam, pad=12)  # room for the n= labels
            if col == 0:
                ax.set_ylabel(name)
    fig.suptitle("Distance from the physical limit (runs that reached the goal; dashed: the bound)")
    fig.tight_layout()
    written += [p for p in save(fig, out, "ratios") if p.suffix == ".png"]
    return written


def aggregate(root: Path, out: Path | None = None, *, plots: bool = True) -> tuple[list[dict], Sweep, Path]:
    """Collect, tabulate and write; (rows, sweep, output dir)."""
    root = Path(root)
    out = Path(out) if out is not None else root / DEFAULT_OUT
    sweep = collect(root)
    rows = table(sweep)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "table.csv", to_csv(rows))
    write_text_atomic(out / "table.md", to_markdown(rows, sweep))
    write_text_atomic(out / "pivot.md", to_pivot(rows))
    if plots:
        plot(rows, sweep, out)
    return rows, sweep, out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m research.aggregate", description=__doc__.split("\n\n")[0])
    parser.add_argument("root", type=Path, help="a sweep directory, e.g. runs/benchmark")
    parser.add_argument("--out", type=Path, default=None, help="output directory (default ROOT/aggregate)")
    parser.add_argument("--no-plots", action="store_true", help="tables only")
    args = parser.parse_args(argv)
    if not args.root.is_dir():
        print(f"error: {args.root} is not a directory", file=sys.stderr)
        return 2
    rows, sweep, out = aggregate(args.root, args.out, plots=not args.no_plots)
    if not sweep.runs and not sweep.incomplete:
        print(f"error: no runs under {args.root} (no plan.json, job.json, metrics.json or episode.rrd found)",
              file=sys.stderr)
        return 2
    print(f"{args.root}: {status_lines(sweep)[0]}\n")
    print(to_markdown(rows, sweep))
    print("Success rate · median time ratio, per planner and family:\n")
    print(to_pivot(rows))
    print(f"written: {out / 'table.csv'}, {out / 'table.md'}, pivot.md" + (", outcomes.png, ratios.png" if not args.no_plots else ""))
    code = exit_code(sweep)
    if code:
        print(f"error: the sweep under {args.root} is not complete (see above): its tables describe "
              f"{len(sweep.runs)} run(s) only", file=sys.stderr)
    return code


if __name__ == "__main__":
    raise SystemExit(main())
