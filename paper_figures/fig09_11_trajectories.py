"""Fig. 9 (paper 5.1, two static obstacles) and Fig. 11 (5.2, two static and
one moving obstacle): the trajectories of IAPF, IAPF-SA and IAPF-MVVO, one
panel each, and a last panel with the distance to the nearest obstacle over
time.

IAPF-SA is stochastic: its panel draws the seed of median time to goal bold
and the other seeds faint. IAPF and IAPF-MVVO are deterministic; when every
seed gives the same episode one is drawn, otherwise (which would be a bug
in the planner, not a figure) they are drawn like SA and a note says so.
A moving obstacle is drawn with its path and dashed circles at a few times,
labelled "t=.. s"; the robots' positions at the same times are marked on
their trajectories.

The distance to the nearest obstacle is the logged ``series/clearance``
(``RunLog.clearance``): surface to surface, the minimum over each step.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle

from paper_figures import style
from paper_figures.sources import (
    Made, Runs, Skipped, drawn, moving_obstacles, outcome_text, representative, same_episode,
)
from research.log.reader import RunLog

PLANNERS = ("iapf", "iapf_sa", "iapf_mvvo")
FIGURES = (
    ("fig09_trajectories_5_1", "paper_5_1", "Fig. 9  Simulation with two static obstacles (paper 5.1)"),
    ("fig11_trajectories_5_2", "paper_5_2", "Fig. 11  Simulation with two static and one moving obstacle (paper 5.2)"),
)


def nice_step(minimum: float) -> float:
    """The smallest of 1, 2, 2.5, 5 x 10^k that is >= minimum."""
    if not math.isfinite(minimum) or minimum <= 0:
        return 5.0
    k = math.floor(math.log10(minimum))
    for m in (1, 2, 2.5, 5, 10):
        if m * 10**k >= minimum - 1e-12:
            return m * 10**k
    return 10 ** (k + 1)


def time_marks(scene: RunLog, reps: list[RunLog]) -> list[float]:
    """Times [s] at which the moving obstacles are drawn: every ``spacing``
    seconds (a round number near the time a mover takes to travel its
    diameter, so its circles barely touch) while it is near a robot, at most 7.

    "Near": within 1 m (surface to surface) of a robot of ``reps`` at the same
    time, one mark of margin either side; without such a time, up to the end
    of the shortest of ``reps``."""
    moving = moving_obstacles(scene)
    if not len(moving):
        return []
    t = scene.times
    centres = scene.obstacle_positions[:, moving]  # (K+1, M, 2)
    speed = np.linalg.norm(centres[-1] - centres[0], axis=1) / t[-1]
    spacing = nice_step(0.9 * float(np.max(2 * scene.obstacle_radii[moving] / np.maximum(speed, 1e-9))))
    near = []
    for r in reps:
        k = min(r.n_steps, scene.n_steps) + 1
        gap = np.linalg.norm(r.positions[:k, None, :] - centres[:k], axis=2) - scene.obstacle_radii[moving] - r.robot_radius
        near += list(r.times[:k][np.any(gap < 1.0, axis=1)])
    t_end = (max(near) + spacing) if near else min(r.times[-1] for r in reps)
    t_end = min(t_end, float(t[-1]))
    marks = list(np.arange(0.0, t_end + 1e-9, spacing))
    while len(marks) > 7:
        spacing *= 2
        marks = list(np.arange(0.0, t_end + 1e-9, spacing))
    return [float(m) for m in marks]


def frame_at(run: RunLog, t: float) -> int | None:
    if t > run.times[-1] + 1e-9:
        return None
    return int(np.argmin(np.abs(run.times - t)))


def mark_discs(scene: RunLog, marks: list[float]) -> list[tuple[float, int, np.ndarray, float]]:
    """(t, obstacle index, centre, radius) of every moving obstacle at every mark."""
    out = []
    for i in moving_obstacles(scene):
        for t in marks:
            k = frame_at(scene, t)
            if k is not None:
                out.append((t, int(i), scene.obstacle_positions[k, i], float(scene.obstacle_radii[i])))
    return out


def draw_scene(ax: Axes, scene: RunLog, marks: list[float]) -> None:
    """Static obstacles, moving obstacles (path + circles at the marks), goal."""
    moving = set(moving_obstacles(scene).tolist())
    static = [i for i in range(len(scene.obstacle_radii)) if i not in moving]
    style.draw_obstacles(ax, scene.obstacle_positions[0, static], scene.obstacle_radii[static],
                         scene.obstacle_from_wall[static] if len(scene.obstacle_from_wall) else None,
                         label="obstacle" if static else None)
    for n, i in enumerate(sorted(moving)):
        path = scene.obstacle_positions[:, i]
        ax.plot(path[:, 0], path[:, 1], color=style.OBSTACLE, lw=1, ls=":", zorder=1,
                label="moving obstacle: its path" if n == 0 else None)
    for t, i, c, r in mark_discs(scene, marks):
        first = t == marks[0]
        ax.add_patch(Circle(tuple(c), r, facecolor=style.OBSTACLE, alpha=0.30 if first else 0.08,
                            edgecolor="none", zorder=1))
        ax.add_patch(Circle(tuple(c), r, facecolor="none", edgecolor=style.OBSTACLE, lw=1.1,
                            ls="-" if first else "--", zorder=1.1,
                            label=("moving obstacle at t = 0 s (solid) and later (dashed)"
                                   if first and i == min(moving) else None)))
        ax.text(c[0] + r * 1.02, c[1], f"t={t:g} s", color=style.WALL, fontsize=7, ha="left", va="center",
                zorder=8, bbox=dict(boxstyle="round,pad=0.12", facecolor="white", edgecolor="none", alpha=0.8))
    style.draw_goal(ax, scene.goal, scene.goal_tolerance)


def draw_mode_switches(ax: Axes, run: RunLog, c: str) -> None:
    """A diamond where the hybrid switched mode (an event), with its modes."""
    if not run.events:
        return
    steps = np.array([s for s, _ in run.events])
    pts = run.positions[np.clip(steps, 0, run.n_steps)]
    ax.plot(pts[:, 0], pts[:, 1], "D", ms=5, mfc="white", mec=c, mew=1.3, zorder=7)
    for (s, text), p in zip(run.events, pts):
        modes = text.split(":")[0].replace("->", "\u2192")
        ax.annotate(modes, p, xytext=(7, -4), textcoords="offset points", fontsize=7, color=c, zorder=8,
                    va="top", bbox=dict(boxstyle="round,pad=0.1", facecolor="white", edgecolor="none", alpha=0.8))


def trajectory_panel(ax: Axes, planner: str, runs: list[RunLog], note: str | None, scene: RunLog,
                     marks: list[float]) -> list[str]:
    """One planner's panel; returns the notes drawn in it."""
    notes = [note] if note else []
    draw_scene(ax, scene, marks)
    style.draw_start(ax, scene.positions[0])
    c = style.colour(planner)
    if not runs:
        ax.set_title(f"{style.label(planner)}: no log")
        style.missing_note(ax, note or f"missing: {planner}")
        return notes
    identical = same_episode(runs)
    rep = runs[0] if identical else representative(runs)
    if not identical:
        for r in runs:
            if r is not rep:
                ax.plot(r.positions[:, 0], r.positions[:, 1], color=c, lw=0.8, alpha=0.3, zorder=3)
        if planner != "iapf_sa":
            notes.append(f"{planner}: seeds give different episodes (expected deterministic)")
    ax.plot(rep.positions[:, 0], rep.positions[:, 1], color=c, lw=2.0, zorder=4)
    style.draw_robot(ax, rep.positions[-1], rep.robot_radius, c)
    if rep.outcome != "reached":
        ax.plot(*rep.positions[-1], "x", color=style.NOT_REACHED, ms=8, mew=2, zorder=8)
    draw_mode_switches(ax, rep, c)
    for t in marks[1:]:
        k = frame_at(rep, t)
        if k is None:
            continue
        p = rep.positions[k]
        ax.plot(*p, "o", ms=3.5, color=c, mec="black", mew=0.5, zorder=7)
        ax.annotate(f"{t:g} s", p, xytext=(-3, 4), textcoords="offset points", ha="right", fontsize=6.5,
                    color="0.15", zorder=8)
    if identical:
        seeds = f"{len(runs)} seeds, all the same episode" if len(runs) > 1 else f"seed {rep.seed}"
    else:
        seeds = f"bold: seed {rep.seed}, median time to goal of {len(runs)} seeds; faint: the others"
    ax.set_title(f"{style.label(planner)}: {outcome_text(rep)}\n({seeds})")
    if note:
        style.missing_note(ax, note, y=0.06, fontsize=7)
    return notes


def clearance_panel(ax: Axes, found: dict[str, tuple[list[RunLog], str | None]]) -> None:
    for planner in PLANNERS:
        runs, note = found[planner]
        c = style.colour(planner)
        if not runs:
            ax.plot([], [], color=c, lw=2, ls=":", label=f"{style.label(planner)}: no log")
            continue
        identical = same_episode(runs)
        rep = runs[0] if identical else representative(runs)
        if not identical:
            for r in runs:
                if r is not rep:
                    ax.plot(r.times, r.clearance, color=c, lw=0.7, alpha=0.25)
        finite = np.isfinite(rep.clearance)
        if not finite.any():
            ax.plot([], [], color=c, lw=1.8, label=f"{style.label(planner)} (no obstacle)")
            continue
        k = int(np.argmin(np.where(finite, rep.clearance, np.inf)))
        ax.plot(rep.times[finite], rep.clearance[finite], color=c, lw=1.8,
                label=f"{style.label(planner)}, seed {rep.seed}: min {rep.clearance[k]:.2f} m at {rep.times[k]:.1f} s")
        ax.plot(rep.times[k], rep.clearance[k], "v", color=c, mec="black", mew=0.6, ms=6, zorder=5)
    ax.axhline(0, color=style.NOT_REACHED, lw=0.8, ls="--", label="contact")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance to the nearest obstacle [m]")
    ax.set_title("Distance to the nearest obstacle\n(surface to surface; faint: the other IAPF-SA seeds)")
    ax.set_ylim(bottom=min(-0.15, ax.get_ylim()[0]))
    ax.legend(loc="upper right", fontsize=7)


def scene_legend(fig, axes: list[Axes], has_sa: bool, has_stuck: bool, has_switch: bool, has_marks: bool):
    """One legend for the scene and markers, shared by the trajectory panels."""
    from matplotlib.lines import Line2D

    handles, labels = [], []
    for ax in axes:
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in labels:
                handles.append(h)
                labels.append(l)
    extra = [(Line2D([], [], color="0.3", lw=2), "robot path (colour: planner); circle: robot at the end")]
    if has_sa:
        extra.append((Line2D([], [], color=style.colour("iapf_sa"), lw=0.8, alpha=0.4), "other seeds"))
    if has_stuck:
        extra.append((Line2D([], [], ls="", marker="x", color=style.NOT_REACHED, ms=7, mew=2), "goal not reached"))
    if has_switch:
        extra.append((Line2D([], [], ls="", marker="D", mfc="white", mec="0.3", ms=5), "mode switch (logged event)"))
    if has_marks:
        extra.append((Line2D([], [], ls="", marker="o", color="0.5", mec="black", mew=0.5, ms=4),
                      "robot at the times of the moving obstacle's circles"))
    for h, l in extra:
        handles.append(h)
        labels.append(l)
    return fig.legend(handles, labels, loc="lower center", ncol=3, frameon=False, bbox_to_anchor=(0.5, 0.0))


@drawn
def trajectories(runs: Runs, name: str, experiment: str, title: str) -> Made | Skipped:
    found = {p: runs.experiment(experiment, p) for p in PLANNERS}
    present = [r for p in PLANNERS for r in found[p][0]]
    if not present:
        return Skipped(name, f"no readable log under {runs.root / experiment}")
    scene = max(present, key=lambda r: r.n_steps)  # the longest run draws the moving obstacles furthest
    reps = [(runs_[0] if same_episode(runs_) else representative(runs_)) for runs_, _ in found.values() if runs_]
    marks = time_marks(scene, reps)
    # the view: every trajectory, every obstacle as drawn, the goal
    moving = set(moving_obstacles(scene).tolist())
    discs = [(scene.obstacle_positions[0, i], scene.obstacle_radii[i])
             for i in range(len(scene.obstacle_radii)) if i not in moving]
    discs += [(c, r) for _, _, c, r in mark_discs(scene, marks)]
    discs.append((scene.goal, 0.3))
    pts = np.concatenate([r.positions for r in present])

    fig, axes = plt.subplots(2, 2, figsize=(10.5, 10.5))
    panels = [axes[0, 0], axes[0, 1], axes[1, 0]]
    style.fit_view(panels[0], pts, discs, margin=0.04)
    xlim, ylim = panels[0].get_xlim(), panels[0].get_ylim()
    notes = []
    for ax, planner in zip(panels, PLANNERS):
        notes += trajectory_panel(ax, planner, *found[planner], scene, marks)
        ax.set_xlim(xlim)
        ax.set_ylim(ylim)
        style.metres(ax)
    clearance_panel(axes[1, 1], found)
    fig.suptitle(title, fontsize=12)
    has_sa = bool(found["iapf_sa"][0]) and not same_episode(found["iapf_sa"][0])
    has_stuck = any(r.outcome != "reached" for r in reps)
    has_switch = any(r.events for r in reps)
    scene_legend(fig, panels, has_sa, has_stuck, has_switch, bool(marks))
    fig.tight_layout(rect=(0, 0.07, 1, 0.97))
    return Made(name, fig, notes)


def make(runs: Runs) -> list[Made | Skipped]:
    return [trajectories(runs, name, experiment, title) for name, experiment, title in FIGURES]
