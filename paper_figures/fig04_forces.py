"""Fig. 4 (paper section 3.2): the forces acting on the robot, from the
paper 5.1 IAPF log: the attractive force F_att (Eq. 14), the repulsive force
F_rep (sum over obstacles, Eq. 15) and the total F = F_att + F_rep (Eq. 8),
drawn as arrows at the robot with the obstacles and the goal.

Two logged steps are drawn: (a) the step where all three arrows are
readable (the step maximising min(|F_rep|, |F|)), (b) the last decision
before the run stopped, where F_att and F_rep almost cancel; (c) plots the
three magnitudes over the run. Forces are in field units; arrows are drawn
at a stated scale in metres per field unit.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from paper_figures import style
from paper_figures.sources import Made, Runs, Skipped, drawn, outcome_text
from research.log.reader import RunLog

EXPERIMENT = "paper_5_1"
PLANNER = "iapf"
NAME = "fig04_forces"
KINDS = ("attractive", "repulsive", "total")
MAGNITUDE = {"attractive": r"$|F_{att}|$", "repulsive": r"$|F_{rep}|$", "total": r"$|F|$"}


def force_at(run: RunLog, step: int) -> dict[str, np.ndarray]:
    """kind -> force vector (2,) at a logged step."""
    out = {}
    for kind in KINDS:
        steps, _, vectors = run.forces[kind]
        i = np.flatnonzero(steps == step)
        if len(i):
            out[kind] = vectors[i[0]]
    return out


def draw_forces(ax: Axes, origin: np.ndarray, forces: dict[str, np.ndarray], scale: float, *,
                offset: float, labels: bool) -> None:
    """Arrows of length scale * |F| at origin. An arrow pointing the same way
    as one drawn before it (within 10 deg) is shifted sideways by offset [m]
    so both stay visible."""
    drawn: list[np.ndarray] = []
    shifts = 0
    for kind in KINDS:
        if kind not in forces:
            continue
        f = forces[kind]
        n = np.linalg.norm(f)
        if n == 0:
            continue
        u = f / n
        o = np.asarray(origin, float)
        if any(float(u @ d) > math.cos(math.radians(10)) for d in drawn):
            shifts += 1
            o = o + shifts * offset * np.array([-u[1], u[0]])
        drawn.append(u)
        style.draw_arrow(ax, o, f * scale, style.FORCE_COLOUR[kind],
                         label=style.FORCE_LABEL[kind] if labels else None)
        ax.annotate(f"{MAGNITUDE[kind]} = {n:.3g}",
                    o + f * scale, xytext=(4, 4), textcoords="offset points", fontsize=7,
                    color=style.FORCE_COLOUR[kind], zorder=9,
                    bbox=dict(boxstyle="round,pad=0.1", facecolor="white", edgecolor="none", alpha=0.8))


def scene(ax: Axes, run: RunLog, step: int) -> None:
    style.draw_obstacles(ax, run.obstacle_positions[step], run.obstacle_radii, run.obstacle_from_wall)
    style.draw_goal(ax, run.goal, run.goal_tolerance)
    style.draw_start(ax, run.positions[0])
    ax.plot(run.positions[:, 0], run.positions[:, 1], color=style.colour(run.planner), lw=1, alpha=0.5,
            label="the whole path")
    style.draw_robot(ax, run.positions[step], run.robot_radius, style.colour(run.planner), label="robot")


@drawn
def make(runs: Runs) -> list[Made | Skipped]:
    found, note = runs.experiment(EXPERIMENT, PLANNER)
    if not found:
        return [Skipped(NAME, note or f"missing: {EXPERIMENT}/{PLANNER}")]
    run = found[0]
    steps = run.forces["total"][0]
    if not len(steps) or not all(len(run.forces[k][0]) == len(steps) for k in KINDS):
        return [Skipped(NAME, f"{run.path}: no force arrows logged")]
    mags = {k: np.linalg.norm(run.forces[k][2], axis=1) for k in KINDS}
    readable = int(steps[np.argmax(np.minimum(mags["repulsive"], mags["total"]))])
    last = int(steps[-1])

    fig = plt.figure(figsize=(12, 8.6))
    grid = fig.add_gridspec(2, 2, height_ratios=[1.5, 1])
    axes = [fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])]
    series_ax = fig.add_subplot(grid[1, :])
    pts = np.concatenate([run.positions, run.goal.reshape(1, 2)])
    discs = list(zip(run.obstacle_positions[0], run.obstacle_radii))
    style.fit_view(axes[0], pts, discs, margin=0.1)
    span = float(np.ptp(axes[0].get_xlim()))
    biggest = max(float(np.linalg.norm(v)) for s in (readable, last) for v in force_at(run, s).values())
    scale = 0.2 * span / max(biggest, 1e-12)  # the longest arrow: 20 % of the view
    offset = 0.012 * span
    for ax, step, title in ((axes[0], readable, "(a) step {s}, t = {t:.2f} s: all three forces readable"),
                            (axes[1], last, "(b) step {s}, t = {t:.2f} s: the last decision, forces cancel")):
        scene(ax, run, step)
        draw_forces(ax, run.positions[step], force_at(run, step), scale, offset=offset, labels=ax is axes[0])
        style.fit_view(ax, pts, discs, margin=0.1)
        style.metres(ax)
        ax.set_title(title.format(s=step, t=run.times[step]))
    axes[0].legend(loc="upper left", fontsize=7, framealpha=0.92)

    t = run.times[steps]
    for kind in KINDS:
        series_ax.plot(t, mags[kind], color=style.FORCE_COLOUR[kind], lw=1.6, label=MAGNITUDE[kind])
    for s, name in ((readable, "a"), (last, "b")):
        series_ax.axvline(run.times[s], color="0.5", ls=":", lw=1)
        series_ax.text(run.times[s], series_ax.get_ylim()[1] * 0.97, f" ({name})", va="top", fontsize=8,
                       color="0.3")
    series_ax.set_xlabel("t [s]")
    series_ax.set_ylabel("magnitude [field units]")
    series_ax.set_title("(c) the force magnitudes over the run")
    series_ax.legend(loc="center right")
    fig.suptitle(f"Fig. 4  The forces acting on the robot: IAPF on the two-static-obstacle layout (paper 5.1),\n"
                 f"seed {run.seed}, {outcome_text(run)}. Arrows at the robot, length {scale:.2f} m per field unit; "
                 "same-direction arrows shifted sideways to stay visible.", fontsize=10)
    fig.tight_layout(rect=(0, 0.0, 1, 0.95))
    return [Made(NAME, fig, [note] if note else [])]
