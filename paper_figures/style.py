"""The look shared by every figure: the paper's colours, discs, markers,
arrows, notes for what is missing, and saving to PNG + PDF.

The paper's conventions (section 5, Fig. 9 and 11): obstacles are red
circles, the goal is a blue circle, IAPF is green, IAPF-SA cyan and
IAPF-MVVO pink; a red bar means the goal was not reached (Fig. 10 and 12).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

DPI = 150

# Planner colours. The paper's "cyan" and "pink" are darkened a little so that
# thin lines stay readable on white and in print.
PLANNER_COLOUR = {
    "apf": "#555555",
    "iapf": "#2ca02c",
    "iapf_sa": "#00a5c8",
    "iapf_mvvo": "#e0379b",
    "iapf_mvvo_plus": "#8c8c00",  # not in the paper: tab10's olive (the one left), darkened
    "vo_tg": "#ff7f0e",
    "vo_mv": "#7b4fc9",
    "dwa": "#8c564b",
    "orca": "#1f77b4",
}
PLANNER_LABEL = {
    "apf": "APF",
    "iapf": "IAPF",
    "iapf_sa": "IAPF-SA",
    "iapf_mvvo": "IAPF-MVVO",
    "iapf_mvvo_plus": "IAPF-MVVO+",
    "vo_tg": "VO-TG",
    "vo_mv": "VO-MV",
    "dwa": "DWA",
    "orca": "ORCA",
}
OBSTACLE = "#d62728"
WALL = "#8c1515"
GOAL = "#1f4fd6"
NOT_REACHED = "#d62728"
START = "black"
FORCE_COLOUR = {"attractive": "#1f3fbf", "repulsive": "#ff7f0e", "total": "black"}
FORCE_LABEL = {"attractive": r"$F_{att}$", "repulsive": r"$F_{rep}$", "total": r"$F = F_{att} + F_{rep}$"}
DANGER = "#b8b8b8"  # the dangerous region of velocity space (Fig. 1)
MISSING = "#b00020"

plt.rcParams.update(
    {
        "font.size": 9,
        "axes.titlesize": 10,
        "axes.labelsize": 9,
        "legend.fontsize": 8,
        "figure.dpi": DPI,
        "savefig.dpi": DPI,
        "axes.grid": True,
        "grid.alpha": 0.25,
        "pdf.fonttype": 42,  # editable text in the PDF
    }
)


def colour(planner: str) -> str:
    return PLANNER_COLOUR.get(planner, "#333333")


def label(planner: str) -> str:
    return PLANNER_LABEL.get(planner, planner)


# --------------------------------------------------------------------------
# the workspace
# --------------------------------------------------------------------------


def draw_obstacles(ax: Axes, centres: np.ndarray, radii: np.ndarray, from_wall: np.ndarray | None = None,
                   *, alpha: float = 0.35, label: str | None = "obstacle", **kw) -> None:
    """Red discs at centres (N, 2) [m] of radii (N,) [m]; wall discs darker."""
    for i, (c, r) in enumerate(zip(centres, radii)):
        wall = from_wall is not None and len(from_wall) > i and bool(from_wall[i])
        edge = WALL if wall else OBSTACLE
        ax.add_patch(Circle(tuple(c), r, facecolor=edge, edgecolor=edge, alpha=alpha, lw=0, zorder=1))
        ax.add_patch(Circle(tuple(c), r, facecolor="none", edgecolor=edge, lw=1.2, zorder=1.1,
                            label=label if i == 0 else None, **kw))


def draw_goal(ax: Axes, goal: np.ndarray, tolerance: float) -> None:
    """The goal: its tolerance disc, and a ring of fixed screen size so it is
    visible at any zoom."""
    ax.add_patch(Circle(tuple(goal), tolerance, facecolor=GOAL, alpha=0.35, edgecolor=GOAL, lw=1, zorder=2))
    ax.plot(*goal, "o", ms=11, mfc="none", mec=GOAL, mew=1.8, zorder=6, label="goal")


def draw_start(ax: Axes, start: np.ndarray) -> None:
    ax.plot(*start, "s", ms=6, mfc="white", mec=START, mew=1.4, zorder=6, label="start")


def draw_robot(ax: Axes, position: np.ndarray, radius: float, colour: str, *, label: str | None = None,
               ls: str = "-", lw: float = 1.2) -> None:
    """The robot's disc outline [m]."""
    ax.add_patch(Circle(tuple(position), radius, facecolor="white", edgecolor=colour, lw=lw, ls=ls,
                        zorder=5, label=label))


def draw_arrow(ax: Axes, origin: np.ndarray, vector: np.ndarray, colour: str, *, label: str | None = None,
               width: float = 0.006, zorder: float = 7, alpha: float = 1.0) -> None:
    """An arrow from origin along vector, both in data units; its head is sized
    in screen units so that short and long arrows stay readable."""
    ax.annotate("", xy=tuple(np.asarray(origin) + np.asarray(vector)), xytext=tuple(origin),
                arrowprops=dict(arrowstyle="-|>,head_length=0.55,head_width=0.28", color=colour, lw=1.8,
                                shrinkA=0, shrinkB=0, alpha=alpha),
                zorder=zorder)
    if label is not None:  # a legend entry: annotations are not picked up by legend()
        ax.plot([], [], color=colour, lw=1.8, marker=">", ms=5, label=label)


def fit_view(ax: Axes, points: np.ndarray, discs: list[tuple[np.ndarray, float]] = (), *, margin: float = 0.08,
             min_span: float = 0.5, max_aspect: float = 4.0) -> None:
    """Equal-aspect limits that hold every point (P, 2) and disc, with a
    relative margin; a view longer than max_aspect times its width is widened
    so that a long straight run does not become a sliver."""
    pts = [np.asarray(points, float).reshape(-1, 2)]
    for c, r in discs:
        c = np.asarray(c, float)
        pts.append(np.array([c - r, c + r]))
    allp = np.concatenate(pts)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = np.maximum(hi - lo, min_span)
    span = np.maximum(span, span.max() / max_aspect)
    mid = (lo + hi) / 2
    lo, hi = mid - span / 2 * (1 + 2 * margin), mid + span / 2 * (1 + 2 * margin)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")


def metres(ax: Axes) -> None:
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="box")


# --------------------------------------------------------------------------
# velocity space
# --------------------------------------------------------------------------


def clip_polygon(polygon: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """Sutherland-Hodgman: a convex or simple polygon (P, 2) clipped to the box
    (xmin, ymin, xmax, ymax); (Q, 2), empty when outside."""
    xmin, ymin, xmax, ymax = box
    out = [np.asarray(p, float) for p in polygon]
    # (axis, bound, keep side): x >= xmin, x <= xmax, y >= ymin, y <= ymax
    for axis, bound, sign in ((0, xmin, 1), (0, xmax, -1), (1, ymin, 1), (1, ymax, -1)):
        if not out:
            break
        src, out = out, []
        for i, cur in enumerate(src):
            prev = src[i - 1]
            cur_in = sign * (cur[axis] - bound) >= 0
            prev_in = sign * (prev[axis] - bound) >= 0
            if cur_in != prev_in:
                t = (bound - prev[axis]) / (cur[axis] - prev[axis])
                out.append(prev + t * (cur - prev))
            if cur_in:
                out.append(cur)
    return np.array(out).reshape(-1, 2)


def draw_cones(ax: Axes, cones: np.ndarray, box: tuple[float, float, float, float], *,
               label: str | None = "dangerous (union of the VO cones)") -> None:
    """The union of the VO cones (M, 4, 2) as opaque grey polygons of one
    colour (overlaps do not darken, so the grey is the union), clipped to box."""
    first = True
    for cone in cones:
        outline = cone[:3]  # apex, left end, right end; the 4th point closes it
        clipped = clip_polygon(outline, box)
        if len(clipped) < 3:
            continue
        ax.add_patch(Polygon(clipped, closed=True, facecolor=DANGER, edgecolor="none", zorder=1,
                             label=label if first else None))
        first = False
    for cone in cones:  # the cone edges over every fill, so each cone stays visible
        clipped = clip_polygon(cone[:3], box)
        if len(clipped) >= 3:
            ax.add_patch(Polygon(clipped, closed=True, facecolor="none", edgecolor="#6f6f6f", lw=0.7, zorder=1.2))


def circle_line(ax: Axes, centre, radius: float, **kw) -> None:
    t = np.linspace(0, 2 * math.pi, 361)
    ax.plot(centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t), **kw)


def velocity_axes(ax: Axes) -> None:
    ax.set_xlabel(r"$v_x$ [m/s]")
    ax.set_ylabel(r"$v_y$ [m/s]")
    ax.set_aspect("equal", adjustable="box")
    ax.axhline(0, color="0.6", lw=0.5, zorder=0.5)
    ax.axvline(0, color="0.6", lw=0.5, zorder=0.5)


def shared_legend(fig: Figure, axes, *, ncol: int = 3, fontsize: float = 8, extra=()):
    """One legend below the panels with every distinct label of axes (and
    extra (handle, label) pairs); the caller leaves room for it at the bottom."""
    handles, labels = [], []
    for ax in axes:
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in labels and not l.startswith("_"):
                handles.append(h)
                labels.append(l)
    for h, l in extra:
        handles.append(h)
        labels.append(l)
    return fig.legend(handles, labels, loc="lower center", ncol=ncol, frameon=False, fontsize=fontsize,
                      bbox_to_anchor=(0.5, 0.0))


# --------------------------------------------------------------------------
# notes and saving
# --------------------------------------------------------------------------


def missing_note(ax: Axes, text: str, *, y: float = 0.5, fontsize: float = 9) -> None:
    """A visible note in the panel for what could not be drawn."""
    ax.text(0.5, y, text, transform=ax.transAxes, ha="center", va="center", color=MISSING, fontsize=fontsize,
            wrap=True, zorder=20,
            bbox=dict(boxstyle="round,pad=0.4", facecolor="#fff3f3", edgecolor=MISSING, lw=1))


def save(fig: Figure, out_dir: Path, name: str, *, stamp: dict[str, str] | None = None,
         formats: tuple[str, ...] = ("png", "pdf")) -> list[Path]:
    """name.png (DPI) and name.pdf in out_dir; the written paths. The PNG
    carries stamp as text chunks (``paper_figures.stamp``) and no Software
    chunk: its bytes change only with its pixels and its stamp."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in formats:
        path = out_dir / f"{name}.{ext}"
        tmp = path.with_name(path.name + ".partial")
        metadata = {"Software": None, **(stamp or {})} if ext == "png" else None
        fig.savefig(tmp, dpi=DPI, bbox_inches="tight", format=ext, metadata=metadata)
        tmp.replace(path)
        paths.append(path)
    plt.close(fig)
    return paths
