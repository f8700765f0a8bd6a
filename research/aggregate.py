"""``python -m research.aggregate SWEEP_DIR [--out DIR]``: a sweep directory
-> one table per planner and scenario family, as CSV and markdown, with plots.

Every run directory under SWEEP_DIR (one that holds a ``metrics.json``, an
``episode.rrd``, its ``.partial``, or Hydra's ``.hydra/``) is either complete
(a readable ``metrics.json`` with every key of ``research.episode.metrics.METRIC_KEYS``)
or not; incomplete runs are counted in their group's ``incomplete`` column and
listed by path with the reason, never dropped silently. Failed jobs recorded
by the progress callback (``research.sweep.progress``) are named with their error.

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
import json
import math
import re
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from research.episode.metrics import METRIC_KEYS, write_text_atomic
from research.sweep.progress import read_progress
from research.episode.simulate import OUTCOMES

RUN_MARKERS = ("metrics.json", "episode.rrd", "episode.rrd.partial", ".hydra")
DEFAULT_OUT = "aggregate"


def family_of(scenario: str) -> str:
    """'crossing_17' -> 'crossing'; hand-made scenario names stay as they are."""
    return re.sub(r"_\d+$", "", scenario)


@dataclass(frozen=True)
class Incomplete:
    path: Path
    reason: str
    family: str | None = None
    planner: str | None = None


@dataclass
class Sweep:
    root: Path
    runs: list[dict] = field(default_factory=list)  # complete metrics.json contents
    incomplete: list[Incomplete] = field(default_factory=list)


def _job_identity(run_dir: Path) -> tuple[str | None, str | None]:
    """(family, planner) of a run that left no metrics, from Hydra's saved
    job config, when there is one."""
    cfg_path = run_dir / ".hydra" / "config.yaml"
    if not cfg_path.is_file():
        return None, None
    try:
        from omegaconf import OmegaConf

        cfg = OmegaConf.load(cfg_path)
        planner = OmegaConf.select(cfg, "planner.name")
        family = OmegaConf.select(cfg, "family.name") or OmegaConf.select(cfg, "scenario.name")
        return (str(family) if family else None), (str(planner) if planner else None)
    except Exception:
        return None, None


def _incomplete_reason(run_dir: Path) -> str:
    if (run_dir / "episode.rrd.partial").exists():
        return "no metrics.json: the episode was interrupted (only episode.rrd.partial)"
    log = run_dir / "run.log"
    if log.is_file():
        lines = [ln for ln in log.read_text(errors="replace").splitlines() if "error" in ln.lower()]
        if lines:
            return f"no metrics.json: {lines[-1].strip()}"
    return "no metrics.json: the job failed or is still running"


def collect(root: Path) -> Sweep:
    """Every run under ``root``, complete or not."""
    root = Path(root)
    sweep = Sweep(root)
    run_dirs = set()
    for marker in RUN_MARKERS:
        for p in root.rglob(marker):
            d = p.parent
            if DEFAULT_OUT in d.relative_to(root).parts[:1] or d == root:
                continue
            run_dirs.add(d)
    for d in sorted(run_dirs):
        path = d / "metrics.json"
        if not path.is_file():
            fam, planner = _job_identity(d)
            sweep.incomplete.append(Incomplete(d, _incomplete_reason(d), fam, planner))
            continue
        try:
            m = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as err:
            fam, planner = _job_identity(d)
            sweep.incomplete.append(Incomplete(d, f"unreadable metrics.json: {err}", fam, planner))
            continue
        missing = [k for k in METRIC_KEYS if k not in m]
        if missing:
            sweep.incomplete.append(Incomplete(
                d, f"metrics.json lacks {', '.join(missing)} (written by an older version?)",
                family_of(str(m.get("scenario", ""))) or None, m.get("planner"),
            ))
            continue
        m["_dir"] = d
        sweep.runs.append(m)
    # jobs the progress callback saw fail, whose directory says nothing more
    _, markers = read_progress(root)
    named = {i.path.resolve() for i in sweep.incomplete}
    for marker in markers.values():
        if marker["status"] == "ok":
            continue
        d = (root / marker.get("output_dir", "")).resolve()
        reason = f"job #{marker['num']} failed: {marker.get('error', '?')}"
        if d in named:
            sweep.incomplete = [
                Incomplete(i.path, reason, i.family, i.planner) if i.path.resolve() == d else i
                for i in sweep.incomplete
            ]
        else:
            sweep.incomplete.append(Incomplete(d, f"{reason} ({marker['overrides']})", *_job_identity(d)))
    return sweep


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
    if sweep.incomplete:
        lines.append("")
        lines.append(f"{len(sweep.incomplete)} incomplete run(s), not in the rates above:")
        for i in sweep.incomplete:
            where = i.path.relative_to(sweep.root) if i.path.is_relative_to(sweep.root) else i.path
            lines.append(f"- `{where}`: {i.reason}")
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
        print(f"error: no runs under {args.root} (no metrics.json, episode.rrd or .hydra/ found)", file=sys.stderr)
        return 2
    print(f"{len(sweep.runs)} complete and {len(sweep.incomplete)} incomplete run(s) under {args.root}\n")
    print(to_markdown(rows, sweep))
    print("Success rate · median time ratio, per planner and family:\n")
    print(to_pivot(rows))
    print(f"written: {out / 'table.csv'}, {out / 'table.md'}, pivot.md" + (", outcomes.png, ratios.png" if not args.no_plots else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
