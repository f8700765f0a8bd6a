"""An extra figure, not in the paper: every gallery scenario with the
trajectories of every planner (runs/gallery/<scenario>/<planner>/), and
each planner's outcome in the legend. It shows at a glance whether the
scenarios behind Fig. 5-7 (and the three others of the gallery) do what
their YAML says."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.transforms import offset_copy

from paper_figures import style
from paper_figures.sources import Made, Runs, Skipped, drawn, outcome_text

NAME = "gallery_overview"
SCENARIOS = ("gravity_imbalance", "local_minimum", "oscillation", "narrow_corridor", "goal_near_obstacle", "u_trap")
PLANNERS = ("apf", "iapf", "iapf_sa", "iapf_mvvo", "vo_tg", "vo_mv")


@drawn
def make(runs: Runs) -> list[Made | Skipped]:
    if not (runs.root / "gallery").is_dir():
        return [Skipped(NAME, f"no {runs.root / 'gallery'} folder")]
    fig, axes = plt.subplots(2, 3, figsize=(16, 12))
    notes = []
    for ax, scenario in zip(axes.ravel(), SCENARIOS):
        found = {p: runs.gallery(scenario, p) for p in PLANNERS}
        present = {p: r for p, (r, _) in found.items() if r is not None}
        missing = [note for _, note in found.values() if note]
        notes += missing
        ax.set_title(scenario)
        if not present:
            ax.axis("off")
            style.missing_note(ax, f"missing: {scenario} (no log for any planner)")
            continue
        base = next(iter(present.values()))
        style.draw_obstacles(ax, base.obstacle_positions[0], base.obstacle_radii, base.obstacle_from_wall)
        style.draw_goal(ax, base.goal, base.goal_tolerance)
        style.draw_start(ax, base.positions[0])
        for h in ax.patches:  # the scene is the same in every panel: one legend entry per planner only
            h.set_label(None)
        for line in ax.lines:
            line.set_label(None)
        for i, (p, r) in enumerate(present.items()):
            # dashes of different lengths: planners that take the same path stay distinguishable
            ax.plot(r.positions[:, 0], r.positions[:, 1], color=style.colour(p), lw=1.6,
                    ls=(0, (6, 1.5 * i)) if i else "-", label=f"{style.label(p)}: {outcome_text(r)}")
            if r.outcome != "reached":
                ax.plot(*r.positions[-1], "x", color=style.colour(p), ms=7, mew=2, zorder=7)
        pts = np.concatenate([r.positions for r in present.values()] + [base.goal[None]])
        style.fit_view(ax, pts, list(zip(base.obstacle_positions[0], base.obstacle_radii)), margin=0.05,
                       max_aspect=2.5)
        style.metres(ax)
        below = offset_copy(ax.transAxes, fig=fig, y=-30, units="points")  # under the x label
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), bbox_transform=below, ncol=2, fontsize=6.5,
                  frameon=False)
        if missing:
            style.missing_note(ax, "\n".join(missing), y=0.08, fontsize=7)
    fig.suptitle("Gallery (not a figure of the paper): every planner on every scenario; x: goal not reached",
                 fontsize=12)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return [Made(NAME, fig, notes)]
