"""Fig. 1-3 (paper section 2): the velocity-space picture of one MVVO step,
from the paper 5.1 IAPF-MVVO log at the first step where MVVO engaged (the
first event whose text says "-> mvvo").

- Fig. 1: the dangerous region (grey: the union of the VO cones, Eq. 3) and
  the safe region (white) in velocity space, next to the workspace at that
  step (the same cones drawn from the robot: the rays tangent to the
  inflated obstacles).
- Fig. 2: the RAV samples (Eq. 4) inside the reachable velocities RV: the
  max-speed circle and the acceleration circle around the current velocity.
- Fig. 3: the TG (left) and MV (right) strategies: the goal-direction ray and
  the MV wedge with the chosen velocity.

Everything is read from the log: cones (``velocity/cones``, truncated at
L = 3 v_max, drawn clipped to the view), RAV samples, MV wedge, the chosen
velocity, v_k, v_max and max_accel (run properties). The TG velocity is not
logged: Fig. 3 draws the fastest RAV sample within half a heading step of the
goal ray instead, and says so; when there is none it says that instead.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from omegaconf import OmegaConf
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Polygon, Rectangle

from paper_figures import style
from paper_figures.sources import Made, Runs, Skipped, drawn, first_event
from research.log.reader import RunLog, VOFrame

EXPERIMENT = "paper_5_1"
PLANNER = "iapf_mvvo"
NAMES = ("fig01_vo_regions", "fig02_rav", "fig03_tg_mv")


# --------------------------------------------------------------------------
# the step and its quantities
# --------------------------------------------------------------------------


class Step:
    """What the figures draw at one VO step k of a run."""

    def __init__(self, run: RunLog, k: int, frame: VOFrame, event: str) -> None:
        self.run, self.k, self.frame, self.event = run, k, frame, event
        self.v = run.velocities[k]  # v_k [m/s]
        self.p = run.positions[k]
        self.max_speed = float(run.properties["max_speed"])
        self.reach = float(run.properties["max_accel"]) * run.dt  # radius of the accel circle [m/s]
        g = run.goal - self.p
        self.goal_dir = g / np.linalg.norm(g)
        # OmegaConf (a declared dependency) parses the logged config YAML
        self.config = OmegaConf.to_container(OmegaConf.create(run.config_yaml)) or {}
        vo = (self.config.get("planner") or {}).get("vo") or {}
        self.margin = float(vo.get("margin", 0.0))
        self.n_headings = int(vo.get("n_headings", 72))

    @property
    def t(self) -> float:
        return float(self.run.times[self.k])

    def overview_box(self) -> tuple[float, float, float, float]:
        """A square around 0 holding the max-speed circle and every cone apex."""
        h = 1.2 * self.max_speed
        apexes = self.frame.cones[:, 0] if len(self.frame.cones) else np.zeros((0, 2))
        if len(apexes):
            h = max(h, float(np.max(np.abs(apexes))) + 0.2 * self.max_speed)
        return (-h, -h, h, h)

    def zoom_box(self) -> tuple[float, float, float, float]:
        """A square around the reachable velocities (the accel circle), the
        RAV samples and the chosen velocity; with 0 when it is close."""
        t = np.linspace(0, 2 * math.pi, 73)
        pts = [self.v + self.reach * np.c_[np.cos(t), np.sin(t)], self.frame.rav.reshape(-1, 2),
               self.frame.chosen.reshape(1, 2)]
        if np.linalg.norm(self.v) < 3 * self.reach:
            pts.append(np.zeros((1, 2)))
        pts = np.concatenate(pts)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        mid, half = (lo + hi) / 2, float(np.max(hi - lo)) / 2 * 1.2
        return (mid[0] - half, mid[1] - half, mid[0] + half, mid[1] + half)

    def tg_sample(self) -> np.ndarray | None:
        """The fastest RAV sample within half a heading step of the goal ray
        (the TG velocity is not logged)."""
        rav = self.frame.rav
        if not len(rav):
            return None
        speed = np.linalg.norm(rav, axis=1)
        cos = (rav @ self.goal_dir) / np.maximum(speed, 1e-12)
        on_ray = (speed > 1e-9) & (cos >= math.cos(math.pi / self.n_headings))
        if not on_ray.any():
            return None
        i = np.flatnonzero(on_ray)[np.argmax(speed[on_ray])]
        return rav[i]


def find_step(runs: Runs) -> Step | str:
    """The first MVVO step of the first readable 5.1 IAPF-MVVO seed, or why not."""
    found, note = runs.experiment(EXPERIMENT, PLANNER)
    if not found:
        return note or f"missing: {EXPERIMENT}/{PLANNER}"
    run = found[0]
    event = first_event(run, "-> mvvo")
    if event is None:
        return f"{run.path}: no event '-> mvvo' (MVVO never engaged)"
    k, text = event
    later = [s for s in sorted(run.vo) if s >= k]
    if not later:
        return f"{run.path}: no VO frame at or after the event at step {k}"
    return Step(run, later[0], run.vo[later[0]], text)


# --------------------------------------------------------------------------
# drawing helpers
# --------------------------------------------------------------------------


def inside_any_cone(points: np.ndarray, cones: np.ndarray) -> np.ndarray:
    """(P,) bool: the points (P, 2) inside some cone triangle (M, 4, 2)."""
    out = np.zeros(len(points), bool)
    for cone in cones:
        a, b, c = cone[:3]
        def side(p, q):
            return (q[0] - p[0]) * (points[:, 1] - p[1]) - (q[1] - p[1]) * (points[:, 0] - p[0])
        s1, s2, s3 = side(a, b), side(b, c), side(c, a)
        out |= ((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))
    return out


def safe_label_point(cones: np.ndarray, radius: float) -> np.ndarray:
    """A point on the circle of the given radius around 0, in the safe region
    and as far (in angle) from the cones as possible: where "safe" goes."""
    angles = np.linspace(0, 2 * math.pi, 360, endpoint=False)
    ring = radius * np.c_[np.cos(angles), np.sin(angles)]
    danger = inside_any_cone(ring, cones)
    if not danger.any():
        return np.array([0.0, -radius])
    if danger.all():
        return np.array([0.0, 0.0])
    idx = np.flatnonzero(danger)
    gap = np.abs(((np.arange(360)[:, None] - idx[None]) + 180) % 360 - 180).min(axis=1)
    return ring[int(np.argmax(gap))]


def draw_lens(ax: Axes, s: Step, *, label: str | None = None) -> None:
    """RV, the lens |v| <= v_max and |v - v_k| <= a dt, filled light green
    under the cones: what stays visible of it is RAV."""
    t = np.linspace(0, 2 * math.pi, 721)
    disc = s.v + s.reach * np.c_[np.cos(t), np.sin(t)]
    inside = np.linalg.norm(disc, axis=1) <= s.max_speed
    if not inside.all():  # clip to the speed disc (rare: only near v_max)
        disc = np.where(inside[:, None], disc, disc / np.linalg.norm(disc, axis=1)[:, None] * s.max_speed)
    ax.add_patch(Polygon(disc, closed=True, facecolor="#bfe8bf", edgecolor="none", zorder=0.9, label=label))


def velocity_base(ax: Axes, s: Step, box, *, labels: bool = True) -> None:
    """RV (green), cones (grey), the max-speed circle, the accel circle, v_k."""
    draw_lens(ax, s, label="RV not in a cone: RAV (reachable and safe)" if labels else None)
    style.draw_cones(ax, s.frame.cones, box, label="dangerous: union of the VO cones" if labels else None)
    style.circle_line(ax, (0, 0), s.max_speed, color="black", lw=1, ls="--",
                      label=rf"$|v| = v_{{max}}$ = {s.max_speed:g} m/s" if labels else None, zorder=3)
    style.circle_line(ax, s.v, s.reach, color="#2a7f2a", lw=1.2,
                      label=(rf"$|v - v_k| = a_{{max}}\,\Delta t$ = {s.reach:g} m/s" if labels else None), zorder=3)
    ax.plot(*s.v, "o", color="black", ms=4, zorder=6, label=r"current velocity $v_k$" if labels else None)
    style.velocity_axes(ax)
    ax.set_xlim(box[0], box[2])
    ax.set_ylim(box[1], box[3])


def zoom_frame(ax: Axes, box, colour: str = "0.2") -> None:
    ax.add_patch(Rectangle((box[0], box[1]), box[2] - box[0], box[3] - box[1], fill=False, ec=colour, lw=1,
                           ls="-", zorder=8))


def label_cones(ax: Axes, cones: np.ndarray, box) -> None:
    for j, cone in enumerate(cones):
        clipped = style.clip_polygon(cone[:3], box)
        if len(clipped) >= 3:
            c = clipped.mean(axis=0)
            ax.text(*c, f"$VO_{{{j + 1}}}$", ha="center", va="center", fontsize=9, color="0.25", zorder=4)


def heading(s: Step) -> str:
    return (f"step {s.k} (t = {s.t:.2f} s) of {s.run.path.parent.parent.name}/{s.run.path.parent.name}: "
            f"event \"{s.event}\"")


# --------------------------------------------------------------------------
# the figures
# --------------------------------------------------------------------------


def fig1(s: Step) -> Made:
    fig, (aw, av) = plt.subplots(1, 2, figsize=(11, 5.4))
    run = s.run
    # (a) the workspace: the cones drawn from the robot, as relative velocities
    obstacles = run.obstacle_positions[s.k]
    style.draw_obstacles(aw, obstacles, run.obstacle_radii, run.obstacle_from_wall)
    inflated = run.obstacle_radii + run.robot_radius + s.margin
    for j, (c, r) in enumerate(zip(obstacles, inflated)):
        aw.add_patch(Circle(tuple(c), r, fill=False, ec=style.OBSTACLE, lw=0.9, ls="--", zorder=1.2,
                            label=(f"inflated by robot radius + margin ({run.robot_radius:g} + {s.margin:g} m)"
                                   if j == 0 else None)))
    aw.plot(run.positions[: s.k + 1, 0], run.positions[: s.k + 1, 1], color=style.colour(PLANNER), lw=1.5,
            label="path so far")
    style.draw_robot(aw, s.p, run.robot_radius, style.colour(PLANNER), label="robot at this step")
    style.draw_goal(aw, run.goal, run.goal_tolerance)
    pts = [run.positions[: s.k + 1], run.goal.reshape(1, 2)]
    style.fit_view(aw, np.concatenate(pts), [(c, r) for c, r in zip(obstacles, inflated)], margin=0.08)
    wbox = (*[aw.get_xlim()[0], aw.get_ylim()[0]], *[aw.get_xlim()[1], aw.get_ylim()[1]])
    reach = 2 * float(np.hypot(wbox[2] - wbox[0], wbox[3] - wbox[1]))
    for j, cone in enumerate(s.frame.cones):
        edges = cone[1:3] - cone[0]
        tri = np.array([s.p, s.p + edges[0] / np.linalg.norm(edges[0]) * reach,
                        s.p + edges[1] / np.linalg.norm(edges[1]) * reach])
        clipped = style.clip_polygon(tri, wbox)
        if len(clipped) >= 3:
            aw.add_patch(Polygon(clipped, closed=True, facecolor="#e4e4e4", edgecolor="none", zorder=0.7,
                                 label="the VO cones drawn from the robot (static obstacles)" if j == 0 else None))
            aw.add_patch(Polygon(clipped, closed=True, facecolor="none", edgecolor="0.5", lw=0.8, zorder=0.8))
    style.metres(aw)
    aw.set_xlim(wbox[0], wbox[2])
    aw.set_ylim(wbox[1], wbox[3])
    aw.set_title("(a) workspace: the robot when MVVO engages")

    # (b) velocity space
    box = s.overview_box()
    style.draw_cones(av, s.frame.cones, box)
    label_cones(av, s.frame.cones, box)
    style.circle_line(av, (0, 0), s.max_speed, color="black", lw=1, ls="--",
                      label=rf"$|v| = v_{{max}}$ = {s.max_speed:g} m/s", zorder=3)
    av.plot(*s.v, "o", color="black", ms=4, zorder=6, label=r"current velocity $v_k$")
    style.velocity_axes(av)
    av.set_xlim(box[0], box[2])
    av.set_ylim(box[1], box[3])
    where = safe_label_point(s.frame.cones, 0.6 * s.max_speed)
    av.text(*where, "safe\n(white)", ha="center", va="center", fontsize=11, color="0.2",
            bbox=dict(boxstyle="round", facecolor="white", edgecolor="0.6"))
    av.set_title(f"(b) velocity space: {len(s.frame.cones)} VO cone(s)")
    style.shared_legend(fig, [aw, av], ncol=3)
    fig.suptitle("Fig. 1  Dangerous (grey) and safe (white) regions\n" + heading(s), fontsize=11)
    fig.tight_layout(rect=(0, 0.14, 1, 0.95))
    return Made(NAMES[0], fig)


def fig2(s: Step) -> Made:
    fig, (ao, az) = plt.subplots(1, 2, figsize=(11, 5.6))
    box, zbox = s.overview_box(), s.zoom_box()
    velocity_base(ao, s, box)
    zoom_frame(ao, zbox)
    ao.set_title("(a) reachable velocities RV: inside both circles")
    velocity_base(az, s, zbox, labels=False)
    rav = s.frame.rav
    az.plot(rav[:, 0], rav[:, 1], ".", color="black", ms=5, zorder=7,
            label=f"RAV samples ({len(rav)}): reachable and outside every cone")
    az.set_title("(b) zoom on RV (the square in (a))")
    style.shared_legend(fig, [ao, az], ncol=3)
    fig.suptitle("Fig. 2  The available velocity vectors that result in safe movement\n"
                 "(RAV: the part of the reachable set outside the cones)\n" + heading(s), fontsize=11)
    fig.tight_layout(rect=(0, 0.14, 1, 0.95))
    return Made(NAMES[1], fig)


def draw_wedge(ax: Axes, s: Step) -> None:
    w = s.frame.wedge
    if len(w) >= 3:
        ax.add_patch(Polygon(w, closed=True, facecolor="#fbe3f1", edgecolor="none", zorder=0.8,
                             label="MV wedge (goal direction $\\pm$ half-angle, radius $v_{max}$)"))
        ax.add_patch(Polygon(w, closed=True, facecolor="none", edgecolor=style.colour(PLANNER), lw=1.2, zorder=2.5))


def draw_goal_ray(ax: Axes, s: Step) -> None:
    end = s.goal_dir * s.max_speed * 1.15
    ax.plot([0, end[0]], [0, end[1]], color=style.GOAL, lw=1.6, ls="-.", zorder=4, label="goal direction (TG ray)")


def draw_choice(ax: Axes, v: np.ndarray, colour: str, label: str) -> None:
    style.draw_arrow(ax, (0, 0), v, colour, label=label, zorder=9)
    ax.plot(*v, "*", color=colour, mec="black", mew=0.5, ms=11, zorder=10)


def fig3(s: Step) -> Made:
    fig, axes = plt.subplots(2, 2, figsize=(10.5, 10.5))
    box, zbox = s.overview_box(), s.zoom_box()
    tg = s.tg_sample()
    chosen = s.frame.chosen
    for row, b in enumerate((box, zbox)):
        for col in range(2):
            ax = axes[row, col]
            velocity_base(ax, s, b, labels=(row == 0))
            if row == 0:
                zoom_frame(ax, zbox)
            else:
                rav = s.frame.rav
                ax.plot(rav[:, 0], rav[:, 1], ".", color="black", ms=4, zorder=7, label=f"RAV samples ({len(rav)})")
            draw_goal_ray(ax, s)
            if col == 0:
                if tg is not None:
                    draw_choice(ax, tg, style.GOAL, f"TG: fastest RAV sample on the goal ray, |v| = "
                                f"{np.linalg.norm(tg):.3f} m/s (not logged)")
            else:
                draw_wedge(ax, s)
                draw_choice(ax, chosen, style.colour(PLANNER),
                            f"MV: chosen velocity (logged), |v| = {np.linalg.norm(chosen):.3f} m/s"
                            + (f", fallback {s.frame.fallback}" if s.frame.fallback not in ("", "none") else ""))
    if tg is None:
        style.missing_note(axes[0, 0], "no RAV sample on the goal ray: the goal direction\n"
                                       "lies in the VO, so TG has no safe velocity towards\n"
                                       "the goal here (TG's fallback is not logged)", y=0.12, fontsize=7.5)
    axes[0, 0].set_title("(a) TG: the fastest safe velocity towards the goal")
    axes[0, 1].set_title("(b) MV: the fastest safe velocity in the wedge")
    axes[1, 0].set_title("(c) TG, zoom on the reachable velocities"
                         + ("\n(no RAV sample on the goal ray)" if tg is None else ""))
    axes[1, 1].set_title("(d) MV, zoom on the reachable velocities")
    style.shared_legend(fig, axes.ravel(), ncol=2)
    fig.suptitle("Fig. 3  The TG (left) and MV (right) strategies\n" + heading(s)
                 + "\nTG is not logged by the planner: (a, c) show the fastest RAV sample within "
                 f"{180 / s.n_headings:.1f} deg of the goal ray", fontsize=10)
    fig.tight_layout(rect=(0, 0.08, 1, 0.95))
    return Made(NAMES[2], fig)


@drawn
def make(runs: Runs) -> list[Made | Skipped]:
    s = find_step(runs)
    if isinstance(s, str):
        return [Skipped(name, s) for name in NAMES]
    return [fig1(s), fig2(s), fig3(s)]
