"""``python -m paper_figures.results_table [--runs runs]``: the metrics of the
paper's two experiments and of the gallery as markdown tables, recomputed
from the .rrd logs (through ``research.log.reader``), for docs/results.md.

Over seeds: mean and [min, max]. Ratios compare means of reached runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from paper_figures.sources import Runs, metrics

PLANNERS = ("iapf", "iapf_sa", "iapf_mvvo")
GALLERY_PLANNERS = ("apf", "iapf", "iapf_sa", "iapf_mvvo", "vo_tg", "vo_mv")
GALLERY = ("gravity_imbalance", "local_minimum", "oscillation", "narrow_corridor", "goal_near_obstacle", "u_trap")


def _spread(values: list[float], unit: str) -> str:
    if not values:
        return "-"
    unit = f" {unit}" if unit else ""
    if max(values) - min(values) < 1e-9:
        return f"{values[0]:.2f}{unit}"
    return f"{np.mean(values):.2f}{unit} [{min(values):.2f}, {max(values):.2f}]"


def experiment_table(runs: Runs, experiment: str) -> tuple[str, dict[str, dict]]:
    rows = ["| planner | seeds | reached | time to goal | path length | min clearance | mode switches |",
            "|---|---|---|---|---|---|---|"]
    summary: dict[str, dict] = {}
    for planner in PLANNERS:
        found, note = runs.experiment(experiment, planner)
        if not found:
            rows.append(f"| {planner} | 0 | {note} | | | | |")
            continue
        ms = [metrics(r) for r in found]
        ok = [m for m in ms if m["reached"]]
        outcomes = sorted({m["outcome"] for m in ms if not m["reached"]})
        reached = f"{len(ok)}/{len(ms)}" + (f" ({', '.join(outcomes)} otherwise)" if outcomes else "")
        times = [m["time_to_goal"] for m in ok]
        summary[planner] = {
            "time": float(np.mean(times)) if times else None,
            "path": float(np.mean([m["path_length"] for m in ok])) if ok else None,
            "clearance": float(np.mean([m["min_clearance"] for m in ms])),
        }
        rows.append(
            f"| {planner} | {len(ms)} | {reached} | {_spread(times, 's')} | "
            f"{_spread([m['path_length'] for m in ms], 'm')} | {_spread([m['min_clearance'] for m in ms], 'm')} | "
            f"{_spread([float(m['mode_switches']) for m in ms], '')} |"
        )
    return "\n".join(rows), summary


def gallery_table(runs: Runs) -> str:
    rows = ["| scenario | " + " | ".join(GALLERY_PLANNERS) + " |", "|---" * (len(GALLERY_PLANNERS) + 1) + "|"]
    for scenario in GALLERY:
        cells = []
        for planner in GALLERY_PLANNERS:
            run, note = runs.gallery(scenario, planner)
            if run is None:
                cells.append(note or "missing")
                continue
            m = metrics(run)
            cells.append(f"{m['outcome']} {m['time_to_goal']:.1f} s" if m["reached"] else m["outcome"])
        rows.append(f"| {scenario} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def ratio(a: float | None, b: float | None) -> str:
    return "n/a" if a is None or b is None else f"{a / b:.2f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m paper_figures.results_table", description=__doc__)
    parser.add_argument("--runs", type=Path, default=Path("runs"))
    args = parser.parse_args(argv)
    runs = Runs(args.runs)
    for experiment in ("paper_5_1", "paper_5_2"):
        table, s = experiment_table(runs, experiment)
        print(f"### {experiment}\n\n{table}\n")
        if "iapf_sa" in s and "iapf_mvvo" in s:
            print(
                f"IAPF-MVVO / IAPF-SA: time {ratio(s['iapf_mvvo']['time'], s['iapf_sa']['time'])}, "
                f"path {ratio(s['iapf_mvvo']['path'], s['iapf_sa']['path'])}\n"
            )
    print(f"### gallery\n\n{gallery_table(runs)}\n")
    for problem in runs.problems:
        print(f"warning: {problem}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
