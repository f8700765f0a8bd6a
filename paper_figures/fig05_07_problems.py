"""Fig. 5-7 (paper section 3.2.3): the problems of the traditional APF, from
the gallery logs (runs/gallery/<scenario>/<planner>/episode.rrd).

- Fig. 5, gravity imbalance: APF collides where IAPF goes around. The
  trajectories, the collision point, the robot's last position before the
  collision and the next one (white, overlapping the obstacle), and the
  forces at the last APF decisions; with the force magnitudes over time (log
  scale: the repulsion wins only in the last steps, too late to brake).
- Fig. 6, local minimum: APF and IAPF at rest, with the attractive and the
  repulsive force cancelling at the final step.
- Fig. 7, local oscillation: the back-and-forth trajectory zoomed, with the
  forces at two consecutive positions R_n and R_n+1 where the motion
  reverses, and the position along the oscillation over time.

A scenario or planner without a log is drawn as a note ("missing:
local_minimum/apf (no log)"); the figure is still written. A panel states
the outcome it shows; it does not assume the scenario behaved as intended.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Rectangle

from paper_figures import style
from paper_figures.sources import Made, Runs, Skipped, drawn, outcome_text
from research.log.reader import RunLog

KINDS = ("attractive", "repulsive", "total")
MAGNITUDE = {"attractive": r"$|F_{att}|$", "repulsive": r"$|F_{rep}|$", "total": r"$|F|$"}
PLANNERS = ("apf", "iapf")


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------


def forces_at(run: RunLog, step: int) -> dict[str, np.ndarray]:
    out = {}
    for kind in KINDS:
        steps, _, vectors = run.forces[kind]
        i = np.searchsorted(steps, step)
        if i < len(steps) and steps[i] == step:
            out[kind] = vectors[i]
    return out


def magnitudes(run: RunLog) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """kind -> (times, |F|) at the frames with forces."""
    return {k: (run.times[run.forces[k][0]], np.linalg.norm(run.forces[k][2], axis=1)) for k in KINDS}


def arrows(ax: Axes, origin: np.ndarray, forces: dict[str, np.ndarray], scale: float, max_len: float, *,
           labels: bool, annotate: bool = True, kinds=KINDS, offset: float = 0.0) -> None:
    """Force arrows of length scale |F| [m], at most max_len; a longer one is
    drawn at max_len, dashed, with its magnitude written at its tip. A
    same-direction arrow is shifted sideways by offset so both stay visible."""
    drawn = []
    for kind in kinds:
        if kind not in forces:
            continue
        f = forces[kind]
        n = float(np.linalg.norm(f))
        if n == 0:
            continue
        u = f / n
        o = np.asarray(origin, float)
        if offset and any(float(u @ d) > math.cos(math.radians(10)) for d in drawn):
            o = o + offset * np.array([-u[1], u[0]])
        drawn.append(u)
        length = scale * n
        clipped = length > max_len
        vec = u * min(length, max_len)
        c = style.FORCE_COLOUR[kind]
        ax.annotate("", xy=tuple(o + vec), xytext=tuple(o),
                    arrowprops=dict(arrowstyle="-|>,head_length=0.5,head_width=0.25", color=c, lw=1.6,
                                    ls="--" if clipped else "-", shrinkA=0, shrinkB=0), zorder=7)
        if labels:
            ax.plot([], [], color=c, lw=1.6, marker=">", ms=5, label=style.FORCE_LABEL[kind])
        if annotate or clipped:
            ax.annotate(f"{MAGNITUDE[kind]} = {n:.3g}" + (" (arrow clipped)" if clipped else ""), o + vec,
                        xytext=(3, 3), textcoords="offset points", fontsize=6.5, color=c, zorder=9,
                        bbox=dict(boxstyle="round,pad=0.1", facecolor="white", edgecolor="none", alpha=0.8))


def scene(ax: Axes, run: RunLog, step: int = 0, *, goal: bool = True, start: bool = True) -> None:
    style.draw_obstacles(ax, run.obstacle_positions[step], run.obstacle_radii, run.obstacle_from_wall)
    if goal:
        style.draw_goal(ax, run.goal, run.goal_tolerance)
    if start:
        style.draw_start(ax, run.positions[0])


def path(ax: Axes, run: RunLog, **kw) -> None:
    kw.setdefault("lw", 1.8)
    ax.plot(run.positions[:, 0], run.positions[:, 1], color=style.colour(run.planner),
            label=f"{style.label(run.planner)}: {outcome_text(run)}", **kw)


def scene_run(found: dict[str, RunLog | None]) -> RunLog | None:
    return next((r for r in found.values() if r is not None), None)


def missing_notes(ax: Axes, notes: list[str], y0: float = 0.5) -> None:
    for i, note in enumerate(notes):
        style.missing_note(ax, note, y=y0 - 0.1 * i, fontsize=8)


def load(runs: Runs, scenario: str, planners=PLANNERS) -> tuple[dict[str, RunLog | None], list[str]]:
    found, notes = {}, []
    for p in planners:
        run, note = runs.gallery(scenario, p)
        found[p] = run
        if note:
            notes.append(note)
    return found, notes


def empty_figure(name: str, title: str, notes: list[str], figsize=(8, 4)) -> Made:
    fig, ax = plt.subplots(figsize=figsize)
    ax.axis("off")
    missing_notes(ax, notes, y0=0.6)
    fig.suptitle(title, fontsize=11)
    return Made(name, fig, notes)


# --------------------------------------------------------------------------
# Fig. 5: gravity imbalance
# --------------------------------------------------------------------------


@drawn
def fig5(runs: Runs) -> Made:
    name, scenario = "fig05_gravity_imbalance", "gravity_imbalance"
    title = "Fig. 5  Gravity imbalance problem (gallery: gravity_imbalance)"
    found, notes = load(runs, scenario)
    base = scene_run(found)
    if base is None:
        return empty_figure(name, title, notes)
    apf = found["apf"]
    fig = plt.figure(figsize=(12, 8.2))
    grid = fig.add_gridspec(2, 2, height_ratios=[0.6, 1.25])
    over = fig.add_subplot(grid[0, :])
    zoom = fig.add_subplot(grid[1, 0])
    mags = fig.add_subplot(grid[1, 1])

    # (a) overview
    scene(over, base)
    for p in PLANNERS:
        if found[p] is not None:
            path(over, found[p])
    pts = np.concatenate([r.positions for r in found.values() if r is not None] + [base.goal[None]])
    style.fit_view(over, pts, list(zip(base.obstacle_positions[0], base.obstacle_radii)), margin=0.03, min_span=2)
    style.metres(over)
    over.set_title("(a) the trajectories")
    if notes:
        missing_notes(over, notes, y0=0.75)

    # (b) zoom on the end of the APF run
    hit = None
    if apf is not None:
        k = apf.n_steps
        hit = int(np.argmin(apf.clearance)) if apf.outcome == "collision" else k
        near = apf.positions[max(0, k - round(1.0 / apf.dt)):]
        obstacle = int(np.argmin(np.linalg.norm(apf.obstacle_positions[k] - apf.positions[k], axis=1)
                                 - apf.obstacle_radii))
        c, r = apf.obstacle_positions[k, obstacle], apf.obstacle_radii[obstacle]
        scene(zoom, apf, k, goal=False, start=False)
        for p in PLANNERS:
            if found[p] is not None:
                zoom.plot(found[p].positions[:, 0], found[p].positions[:, 1], color=style.colour(p), lw=1.5,
                          marker="." if p == "apf" else None, ms=4)
        style.draw_robot(zoom, apf.positions[k - 1], apf.robot_radius, style.colour("apf"),
                         label=f"APF robot at its last decision (step {k - 1})")
        zoom.add_patch(Circle(tuple(apf.positions[k]), apf.robot_radius, facecolor="white", edgecolor="black",
                              lw=1.2, ls="--", zorder=5.5, alpha=0.9,
                              label=f"next position (step {k}): {apf.outcome}"))
        if apf.outcome == "collision":
            zoom.plot(*apf.positions[hit], "X", color=style.NOT_REACHED, ms=10, mec="black", mew=0.6, zorder=9,
                      label=f"collision, clearance {apf.clearance[hit]:.3f} m")
        # forces at the last decisions, 0.25 s apart
        gap = max(1, round(0.25 / apf.dt))
        chosen = [s for s in range(k - 1, -1, -gap)][:3]
        span = 2.4 * (r + apf.robot_radius)
        att = max(float(np.linalg.norm(forces_at(apf, s).get("attractive", np.zeros(2)))) for s in chosen)
        scale = 0.35 * span / max(att, 1e-12)  # F_att: about a third of the view
        for j, s in enumerate(chosen):
            arrows(zoom, apf.positions[s], forces_at(apf, s), scale, 0.45 * span, labels=(j == 0),
                   annotate=(j == 0), kinds=("attractive", "repulsive"))
        centre = (c + apf.positions[k - 1]) / 2
        zoom.set_xlim(centre[0] - span, centre[0] + span)
        zoom.set_ylim(centre[1] - 0.75 * span, centre[1] + 0.75 * span)
        style.metres(zoom)
        zoom.set_title(f"(b) APF's last {len(chosen)} decisions, {gap * apf.dt:.2f} s apart: forces at the robot\n"
                       f"({scale:.2f} m per field unit; clipped arrows dashed)", fontsize=9)
        zoom.legend(loc="upper left", fontsize=6.5, framealpha=0.92)
        over.add_patch(Rectangle((centre[0] - span, centre[1] - 0.75 * span), 2 * span, 1.5 * span, fill=False,
                                 ec="0.3", lw=0.8, ls=":", zorder=8))

        # (c) magnitudes over time, log scale
        m = magnitudes(apf)
        for kind in ("attractive", "repulsive"):
            t, v = m[kind]
            positive = v > 0  # zero outside the influence distance: not drawable on a log axis
            mags.semilogy(t[positive], v[positive], color=style.FORCE_COLOUR[kind], lw=1.6,
                          label=f"APF {MAGNITUDE[kind]}" + (" (0 before)" if not positive.all() else ""))
        handles, labels = [], []
        speed = apf.series.get("series/speed")
        if speed is not None:
            twin = mags.twinx()
            twin.plot(apf.times[speed[0]], speed[1], color="0.4", lw=1.2, ls="--", label="APF speed (right axis)")
            twin.set_ylabel("speed [m/s]")
            twin.grid(False)
            handles, labels = twin.get_legend_handles_labels()
        if apf.outcome == "collision":
            mags.axvline(apf.times[hit], color=style.NOT_REACHED, lw=1, ls=":", label="collision")
        mags.set_xlabel("t [s]")
        mags.set_ylabel("force magnitude [field units], log scale")
        mags.set_title("(c) APF: the pull dominates until the last steps")
        h0, l0 = mags.get_legend_handles_labels()
        mags.legend(h0 + handles, l0 + labels, loc="upper left", fontsize=7)
        over.plot(*apf.positions[hit], "X", color=style.NOT_REACHED, ms=9, mec="black", mew=0.6, zorder=9,
                  label="APF collision point" if apf.outcome == "collision" else f"APF end: {apf.outcome}")
    else:
        for ax in (zoom, mags):
            ax.axis("off")
            style.missing_note(ax, f"missing: {scenario}/apf (no log)")
    over.legend(loc="upper center", fontsize=7, framealpha=0.92, ncol=3)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return Made(name, fig, notes)


# --------------------------------------------------------------------------
# Fig. 6: local minimum
# --------------------------------------------------------------------------


@drawn
def fig6(runs: Runs) -> Made:
    name, scenario = "fig06_local_minimum", "local_minimum"
    title = "Fig. 6  Local minimum problem (gallery: local_minimum): forces at the final step"
    found, notes = load(runs, scenario)
    base = scene_run(found)
    if base is None:
        return empty_figure(name, title, notes)
    fig, axes = plt.subplots(2, len(PLANNERS), figsize=(5.5 * len(PLANNERS), 8.2), height_ratios=[1.2, 1])
    for col, p in enumerate(PLANNERS):
        ax, sx = axes[0, col], axes[1, col]
        run = found[p]
        scene(ax, base)
        if run is None:
            ax.set_title(f"{style.label(p)}: no log")
            style.missing_note(ax, f"missing: {scenario}/{p} (no log)")
            sx.axis("off")
            style.fit_view(ax, base.positions, list(zip(base.obstacle_positions[0], base.obstacle_radii))
                           + [(base.goal, 0.3)])
            style.metres(ax)
            continue
        path(ax, run)
        k = run.n_steps - 1  # the last decision
        style.draw_robot(ax, run.positions[-1], run.robot_radius, style.colour(p), label="robot at the end")
        style.fit_view(ax, run.positions, list(zip(run.obstacle_positions[0], run.obstacle_radii))
                       + [(run.goal, 0.3)], margin=0.08)
        span = float(np.ptp(ax.get_xlim()))
        f = forces_at(run, k)
        biggest = max((float(np.linalg.norm(v)) for v in f.values()), default=1.0)
        arrows(ax, run.positions[k], f, 0.25 * span / max(biggest, 1e-12), 0.4 * span, labels=True,
               offset=0.012 * span)
        style.metres(ax)
        ax.set_title(f"{style.label(p)}: {outcome_text(run)}\nforces at the last decision (step {k})")
        ax.legend(loc="best", fontsize=7, framealpha=0.92)
        m = magnitudes(run)
        for kind in KINDS:
            t, v = m[kind]
            positive = v > 0  # zero outside the influence distance: not drawable on a log axis
            sx.semilogy(t[positive], v[positive], color=style.FORCE_COLOUR[kind], lw=1.5,
                        label=MAGNITUDE[kind] + (" (0 before)" if not positive.all() else ""))
        sx.set_xlabel("t [s]")
        sx.set_ylabel("force magnitude [field units]")
        sx.set_title(f"{style.label(p)}: |F| falls as the forces cancel")
        sx.legend(loc="best", fontsize=7)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return Made(name, fig, notes)


# --------------------------------------------------------------------------
# Fig. 7: oscillation
# --------------------------------------------------------------------------


def reversals(run: RunLog, min_step: float = 1e-4, cos: float = -0.9) -> np.ndarray:
    """Frames k where the step into k and the step out of k point in opposite
    directions (cosine below cos): the robot turned back at p_k."""
    d = np.diff(run.positions, axis=0)
    n = np.linalg.norm(d, axis=1)
    ok = n > min_step
    u = np.where(ok[:, None], d / np.maximum(n, 1e-300)[:, None], 0)
    c = np.sum(u[1:] * u[:-1], axis=1)
    return np.flatnonzero((c < cos) & ok[1:] & ok[:-1]) + 1


def zoom_at(ax: Axes, run: RunLog, n: int, other: int, label: str, other_label: str, w0: int, w1: int) -> None:
    """The robot at p_n with the forces of decision n, the positions of the
    window, and the step to p_other.

    An oscillation of a few millimetres is invisible at the robot's scale:
    when the window is smaller than the robot, the zoom is drawn in
    millimetres around the window's mean position, with the robot's centre
    as a marker (its disc would cover the whole view)."""
    p = run.positions
    c = style.colour(run.planner)
    seg = p[w0 : w1 + 1]
    extent = float(np.max(seg.max(axis=0) - seg.min(axis=0)))
    small = extent < run.robot_radius
    centre = seg.mean(axis=0) if small else p[n]
    k = 1000.0 if small else 1.0  # view units per metre

    def view(xy):
        return (np.asarray(xy, float) - centre) * k

    half = max(2.5 * extent, 1e-3) * k if small else max(3.0 * run.robot_radius, 1.6 * extent)
    if not small:
        style.draw_obstacles(ax, view(run.obstacle_positions[n]), run.obstacle_radii * k, run.obstacle_from_wall)
    v = view(seg)
    ax.plot(v[:, 0], v[:, 1], "-", color=c, lw=0.8, marker=".", ms=5, alpha=0.6, zorder=3,
            label=f"positions of steps {w0}..{w1}")
    if small:
        ax.plot(*view(p[other]), "o", ms=9, mfc="white", mec="0.5", mew=1.2, zorder=6, label=f"{other_label}")
        ax.plot(*view(p[n]), "o", ms=9, mfc="white", mec=c, mew=2, zorder=6, label=f"{label}: the robot's centre")
    else:
        style.draw_robot(ax, view(p[other]), run.robot_radius * k, "0.55", ls="--", lw=1.0)
        style.draw_robot(ax, view(p[n]), run.robot_radius * k, c, lw=1.5)
    ax.annotate(label, view(p[n]), xytext=(0, -16), textcoords="offset points", fontsize=10, ha="center", va="top",
                zorder=10)
    f = forces_at(run, n)
    biggest = max([float(np.linalg.norm(x)) for x in f.values()] or [1.0])
    scale = 0.6 * half / max(biggest, 1e-12)
    arrows(ax, view(p[n]), f, scale, 0.9 * half, labels=True, annotate=True, offset=0.08 * half)
    if np.linalg.norm(p[other] - p[n]) > 0:
        ax.annotate("", xy=tuple(view(p[other])), xytext=tuple(view(p[n])), zorder=8,
                    arrowprops=dict(arrowstyle="-|>", color=c, lw=1.4, shrinkA=5, shrinkB=5,
                                    connectionstyle="arc3,rad=-0.4"))
        ax.plot([], [], color=c, lw=1.4, label=f"the step to {other_label}")
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_aspect("equal", adjustable="box")
    if small:
        ax.set_xlabel(f"x - ({centre[0]:.3f} m)  [mm]")
        ax.set_ylabel(f"y - ({centre[1]:.3f} m)  [mm]")
        note = f"\nview {2 * half:.0f} mm wide: the robot's disc (r = {run.robot_radius:g} m) is not drawn"
    else:
        ax.set_xlabel(f"x - ({centre[0]:.2f} m)  [m]")
        ax.set_ylabel(f"y - ({centre[1]:.2f} m)  [m]")
        note = ""
    ax.legend(loc="upper left", fontsize=6.5, framealpha=0.92)
    unit = "mm" if small else "m"
    ax.set_title(f"{label} (step {n}, t = {run.times[n]:.2f} s): forces at {scale:.2g} {unit} per field unit{note}",
                 fontsize=9)


@drawn
def fig7(runs: Runs) -> Made:
    name, scenario = "fig07_oscillation", "oscillation"
    title = "Fig. 7  Local oscillation problem (gallery: oscillation)"
    found, notes = load(runs, scenario)
    base = scene_run(found)
    if base is None:
        return empty_figure(name, title, notes)
    turns = {p: (reversals(r) if r is not None else np.zeros(0, int)) for p, r in found.items()}
    oscillating = [p for p in PLANNERS if len(turns[p])]
    fig = plt.figure(figsize=(11, 11.5))
    grid = fig.add_gridspec(3, 2, height_ratios=[0.55, 1.2, 0.7])
    for col, p in enumerate(PLANNERS):
        ax = fig.add_subplot(grid[0, col])
        run = found[p]
        scene(ax, base)
        if run is None:
            ax.set_title(f"{style.label(p)}: no log")
            style.missing_note(ax, f"missing: {scenario}/{p} (no log)")
            style.fit_view(ax, base.positions, list(zip(base.obstacle_positions[0], base.obstacle_radii))
                           + [(base.goal, 0.3)])
        else:
            path(ax, run)
            style.draw_robot(ax, run.positions[-1], run.robot_radius, style.colour(p))
            style.fit_view(ax, run.positions, list(zip(run.obstacle_positions[0], run.obstacle_radii))
                           + [(run.goal, 0.3)], margin=0.06)
            ax.set_title(f"{style.label(p)}: {outcome_text(run)}, {len(turns[p])} reversals")
            if not len(turns[p]):
                style.missing_note(ax, f"{style.label(p)} never reversed its direction", y=0.15, fontsize=8)
        style.metres(ax)
        ax.legend(loc="best", fontsize=6.5, framealpha=0.92)
    if not oscillating:
        ax = fig.add_subplot(grid[1:, :])
        ax.axis("off")
        style.missing_note(ax, "no planner reversed its direction in this scenario: no oscillation to zoom on")
        fig.suptitle(title, fontsize=11)
        fig.tight_layout(rect=(0, 0, 1, 0.97))
        return Made(name, fig, notes + ["no oscillation in the logs"])
    p = oscillating[0]  # APF first: the traditional field is the one the paper shows oscillating
    run = found[p]
    # R_n, R_n+1: the last reversal with a decision after it, as in the paper's two alternating cases
    n = int(max(t for t in turns[p] if t <= run.n_steps - 2)) if any(turns[p] <= run.n_steps - 2) else None
    if n is None:
        notes.append(f"{p}: the only reversal is at the last step")
        n = int(turns[p][-1]) - 1
    w0, w1 = max(0, n - round(1.0 / run.dt)), min(run.n_steps, n + round(0.5 / run.dt))
    zoom_at(fig.add_subplot(grid[1, 0]), run, n, n + 1, r"$R_n$", r"$R_{n+1}$", w0, w1)
    zoom_at(fig.add_subplot(grid[1, 1]), run, n + 1, n, r"$R_{n+1}$", r"$R_n$", w0, w1)
    sx = fig.add_subplot(grid[2, :])
    seg = run.positions[w0 : w1 + 1]
    centred = seg - seg.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0] if len(seg) > 2 else np.array([1.0, 0.0])
    for q in oscillating:
        r = found[q]
        along = (r.positions - seg.mean(axis=0)) @ axis * 1000.0  # [mm]
        t0 = max(0, int(turns[q][0]) - round(0.3 / r.dt))
        sx.plot(r.times[t0:], along[t0:], color=style.colour(q), lw=1.3, label=style.label(q))
        tq = turns[q]
        sx.plot(r.times[tq], along[tq], "o", ms=3, mfc="white", mec="black", mew=0.6,
                label="reversal" if q == oscillating[0] else None)
    sx.axvspan(run.times[w0], run.times[w1], color="0.9", zorder=0, label="window of the zooms")
    sx.axvline(run.times[n], color="0.3", lw=0.8, ls=":")
    sx.set_xlabel("t [s]")
    sx.set_ylabel("position along the oscillation [mm]")
    sx.set_title(f"{style.label(p)}: position along the main direction of the back-and-forth motion")
    sx.legend(loc="best", fontsize=7)
    fig.suptitle(title + f"\n{style.label(p)} alternates between $R_n$ and $R_{{n+1}}$: "
                 "the two cases occur one after the other", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return Made(name, fig, notes)


def make(runs: Runs) -> list[Made | Skipped]:
    return [fig5(runs), fig6(runs), fig7(runs)]
