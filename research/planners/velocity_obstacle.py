"""Velocity Obstacle planners: To Goal (TG, 2.3.1) and Maximum Velocity (MV, 2.3.2).

Reference: P. Fiorini and Z. Shiller, "Motion planning in dynamic environments
using velocity obstacles", IJRR 1998; the paper, section 2. The geometry
(eq. 1-4) lives in ``research.velocity_obstacle``; this module turns it into
planners and into the velocity-space diagnostics of the log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from research import velocity_obstacle as vo
from research.config import VOConfig
from research.planners.base import Diagnostics, Observation, VODiagnostics


def observation_cones(obs: Observation, cfg: VOConfig) -> "vo.Cones":
    """The VO of every obstacle seen from the robot (eq. 1-2)."""
    return vo.velocity_obstacles(
        obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities,
        horizon=cfg.horizon, margin=cfg.margin,
    )


def choose_velocity(
    obs: Observation, cfg: VOConfig, strategy: str, cones: "vo.Cones | None" = None
) -> tuple[np.ndarray, VODiagnostics]:
    """One VO decision with the given strategy ("tg" or "mv") and its picture.
    ``cones``: this observation's cones, if the caller has built them already."""
    if cones is None:
        cones = observation_cones(obs, cfg)
    args = (obs.position, obs.goal, obs.velocity, obs.max_speed, obs.max_accel, obs.dt, cones)
    if strategy == "tg":
        choice = vo.to_goal(*args, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds)
    elif strategy == "mv":
        choice = vo.max_velocity(
            *args, half_angle=cfg.half_angle, widen_step=cfg.widen_step, accept_stop=cfg.accept_stop,
            n_headings=cfg.n_headings, n_speeds=cfg.n_speeds,
        )
    else:
        raise ValueError(f"VO strategy must be 'tg' or 'mv', got {strategy!r}")
    samples = vo.reachable_velocity_samples(
        obs.velocity, obs.max_speed, obs.max_accel, obs.dt, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds
    )
    to_goal = obs.goal - obs.position
    goal_angle = math.atan2(to_goal[1], to_goal[0]) if np.any(to_goal) else 0.0
    edges = cones.edge_directions()
    diag = VODiagnostics(
        apex=cones.apex,
        left=edges[:, 0],
        right=edges[:, 1],
        rav=vo.rav_samples(samples, cones),
        goal_angle=goal_angle,
        half_angle=float(choice.half_angle_used),
        chosen=choice.velocity,
        fallback=choice.fallback,
    )
    return choice.velocity, diag


@dataclass(frozen=True)
class VOPlanner:
    """A pure VO planner: every step picks a velocity from RAV (eq. 4)."""

    cfg: VOConfig
    strategy: str  # "tg" or "mv"
    can_escape: ClassVar[bool] = False

    @property
    def name(self) -> str:  # type: ignore[override]
        return f"vo_{self.strategy}"

    @property
    def modes(self) -> tuple[str, ...]:  # type: ignore[override]
        return (self.strategy,)

    def reset(self, obs: Observation, rng: np.random.Generator) -> None:
        return None

    def step(self, obs: Observation, state: None):
        command, diag = choose_velocity(obs, self.cfg, self.strategy)
        return command, None, Diagnostics(self.strategy, command, vo=diag)
