"""Fig. 10 (paper 5.1) and Fig. 12 (5.2): three bar charts per experiment:
the time to reach the goal, the distance to the closest obstacle and the
distance travelled, for IAPF, IAPF-SA and IAPF-MVVO.

The panels are in the order of the paper's caption (time left, closest
obstacle in the middle, distance travelled right). The numbers are
recomputed from the logs (``research.log.reader.metrics_from_log``), not read
from metrics.json. A bar is red and hatched where the goal was not reached;
its time is then the time the run lasted. Over seeds a bar is the mean, its
error bar the min-max range and the dots the single seeds; a deterministic
planner whose seeds all give the same episode shows one value.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Patch

from paper_figures import style
from paper_figures.sources import Made, Runs, Skipped, drawn, metrics, same_episode
from research.log.reader import RunLog

PLANNERS = ("iapf", "iapf_sa", "iapf_mvvo")
FIGURES = (
    ("fig10_metrics_5_1", "paper_5_1", "Fig. 10  The obtained data, two static obstacles (paper 5.1)"),
    ("fig12_metrics_5_2", "paper_5_2", "Fig. 12  The obtained data, two static and one moving obstacle (paper 5.2)"),
)
# (metric key, panel title, unit)
PANELS = (
    ("time", "Time to reach the goal", "s"),
    ("min_clearance", "Distance to the closest obstacle", "m"),
    ("path_length", "Distance travelled", "m"),
)


def values(runs: list[RunLog]) -> dict[str, np.ndarray]:
    """Per metric, one value per run: time (time to goal, or the time the
    run lasted when not reached), min_clearance, path_length; and reached."""
    ms = [metrics(r) for r in runs]
    return {
        "time": np.array([m["time_to_goal"] if m["reached"] else m["sim_time"] for m in ms], float),
        "min_clearance": np.array([np.nan if m["min_clearance"] is None else m["min_clearance"] for m in ms], float),
        "path_length": np.array([m["path_length"] for m in ms], float),
        "reached": np.array([m["reached"] for m in ms], bool),
        "outcome": np.array([m["outcome"] for m in ms]),
    }


def tick_label(planner: str, runs: list[RunLog]) -> str:
    if not runs:
        return f"{style.label(planner)}\nno log"
    if len(runs) == 1:
        return f"{style.label(planner)}\nseed {runs[0].seed}"
    if same_episode(runs):
        return f"{style.label(planner)}\n{len(runs)} seeds,\nall identical"
    return f"{style.label(planner)}\nmean of\nn = {len(runs)} seeds"


def bar_panel(ax: Axes, key: str, title: str, unit: str, found: dict[str, tuple[list[RunLog], str | None]]) -> None:
    x = np.arange(len(PLANNERS))
    top = 0.0
    for i, planner in enumerate(PLANNERS):
        runs, note = found[planner]
        if not runs:
            ax.text(i, 0, "missing\n(no log)", ha="center", va="bottom", color=style.MISSING, fontsize=8,
                    bbox=dict(boxstyle="round,pad=0.3", facecolor="#fff3f3", edgecolor=style.MISSING))
            continue
        v = values(runs)
        data = v[key]
        ok = np.isfinite(data)
        if not ok.any():
            ax.text(i, 0, "n/a", ha="center", va="bottom", fontsize=8)
            continue
        mean = float(np.mean(data[ok]))
        failed = int(np.count_nonzero(~v["reached"]))
        c = style.NOT_REACHED if failed else style.colour(planner)
        ax.bar(i, mean, width=0.6, color=c, alpha=0.85 if failed else 0.9, edgecolor="black", lw=0.8,
               hatch="//" if failed else None, zorder=2)
        spread = len(runs) > 1 and not same_episode(runs)
        if spread:
            lo, hi = float(np.min(data[ok])), float(np.max(data[ok]))
            ax.errorbar(i, mean, yerr=[[mean - lo], [hi - mean]], color="black", capsize=6, lw=1.2, zorder=4)
            jitter = np.linspace(-0.15, 0.15, len(data))
            ax.scatter(i + jitter[ok], data[ok], s=12, color="white", edgecolor="black", lw=0.7, zorder=5)
            top = max(top, hi)
        else:
            top = max(top, mean)
        text = f"{mean:.2f} {unit}" if abs(mean) < 10 else f"{mean:.1f} {unit}"
        if failed:
            outcomes = sorted(set(v["outcome"][~v["reached"]]))
            text += ("\nnot reached" if failed == len(runs) else f"\n{failed} of {len(runs)} not reached")
            text += f" ({', '.join(outcomes)})"
        y = max(float(np.max(data[ok])) if spread else mean, 0.0)
        ax.annotate(text, (i, y), xytext=(0, 4), textcoords="offset points", ha="center", va="bottom",
                    fontsize=7.5, zorder=6)
    ax.set_xticks(x, [tick_label(p, found[p][0]) for p in PLANNERS], fontsize=8)
    ax.set_xlim(-0.6, len(PLANNERS) - 0.4)
    low = min(0.0, ax.get_ylim()[0])
    ax.set_ylim(low, max(top * 1.25, 1e-3))
    ax.axhline(0, color="black", lw=0.8)
    ax.set_title(title)
    ax.set_ylabel(f"[{unit}]")
    ax.grid(axis="x", visible=False)


@drawn
def bars(runs: Runs, name: str, experiment: str, title: str) -> Made | Skipped:
    found = {p: runs.experiment(experiment, p) for p in PLANNERS}
    if not any(found[p][0] for p in PLANNERS):
        return Skipped(name, f"no readable log under {runs.root / experiment}")
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.4))
    for ax, (key, panel_title, unit) in zip(axes, PANELS):
        bar_panel(ax, key, panel_title, unit, found)
    axes[1].set_title("Distance to the closest obstacle\n(surface to surface, minimum over the run)")
    fig.suptitle(title, fontsize=12)
    handles = [Patch(facecolor=style.colour(p), edgecolor="black", label=style.label(p)) for p in PLANNERS]
    handles.append(Patch(facecolor=style.NOT_REACHED, edgecolor="black", hatch="//",
                         label="goal not reached (time: how long the run lasted)"))
    fig.legend(handles=handles, loc="lower center", ncol=4, frameon=False, bbox_to_anchor=(0.5, 0.0))
    fig.text(0.5, 0.065, "Over seeds: bar = mean, error bar = min-max range, dots = single seeds. "
             "Values recomputed from the .rrd logs.", ha="center", fontsize=8, color="0.3")
    fig.tight_layout(rect=(0, 0.1, 1, 0.95))
    notes = [note for p in PLANNERS for note in [found[p][1]] if note]
    return Made(name, fig, notes)


def make(runs: Runs) -> list[Made | Skipped]:
    return [bars(runs, name, experiment, title) for name, experiment, title in FIGURES]
