"""Velocity Obstacle planners: To Goal (TG, 2.3.1) and Maximum Velocity (MV, 2.3.2).

Reference: P. Fiorini and Z. Shiller, "Motion planning in dynamic environments
using velocity obstacles", IJRR 1998; the paper, section 2. The geometry and
the decisions (eq. 1-4, TG, MV) live in ``research.maths.velocity_obstacles``;
this module turns an ``Observation`` into their arguments, makes them
planners, and draws the velocity-space diagnostics of the log, only when read.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from research.config import VOConfig
from research.maths import velocity_obstacles as vo
from research.planners.base import Diagnostics, Observation, Picture, VODiagnostics

STRATEGIES = ("tg", "mv")


def in_union(v: np.ndarray, obs: Observation, cfg: VOConfig) -> bool:
    """Velocity ``v`` (2,) [m/s] is in the dangerous region of ``obs`` (eq. 3)."""
    return vo.in_union(v, obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii,
                       obs.obstacle_velocities, cfg.margin, cfg.horizon)


def observation_cones(obs: Observation, cfg: VOConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The VO of every obstacle seen from the robot (eq. 1-2), as drawn: apex,
    left and right edge directions, (N, 2) each."""
    return vo.cone_edges(obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii,
                         obs.obstacle_velocities, cfg.margin)


def velocity_picture(obs: Observation, cfg: VOConfig) -> Picture:
    """The cones (apex, left and right edge directions) and the sampled RAV
    (eq. 4) of one observation, as the log draws them."""
    return vo.picture(
        obs.position, obs.velocity, obs.max_speed, obs.max_accel, obs.dt, obs.radius, obs.obstacle_centers,
        obs.obstacle_radii, obs.obstacle_velocities, horizon=cfg.horizon, margin=cfg.margin,
        n_headings=cfg.n_headings, n_speeds=cfg.n_speeds,
    )


def choose_velocity(obs: Observation, cfg: VOConfig, strategy: str) -> tuple[np.ndarray, VODiagnostics]:
    """One VO decision with the given strategy ("tg" or "mv") and its picture
    (drawn when read)."""
    arrays = (obs.position, obs.goal, obs.velocity, obs.max_speed, obs.max_accel, obs.dt, obs.radius,
              obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities)
    if strategy == "tg":
        velocity, fallback, half_angle = vo.to_goal(
            *arrays, horizon=cfg.horizon, margin=cfg.margin, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds
        )
    elif strategy == "mv":
        velocity, fallback, half_angle = vo.max_velocity(
            *arrays, horizon=cfg.horizon, margin=cfg.margin, half_angle=cfg.half_angle, widen_step=cfg.widen_step,
            accept_stop=cfg.accept_stop, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds,
        )
    else:
        raise ValueError(f"VO strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    tx, ty = (obs.goal - obs.position).tolist()
    goal_angle = math.atan2(ty, tx) if (tx != 0.0 or ty != 0.0) else 0.0
    picture = functools.partial(velocity_picture, obs, cfg)
    return velocity, VODiagnostics(picture, goal_angle, half_angle, velocity, fallback)


@dataclass(frozen=True)
class VOPlanner:
    """A pure VO planner: every step picks a velocity from RAV (eq. 4)."""

    cfg: VOConfig
    strategy: str  # "tg" or "mv"
    can_escape: ClassVar[bool] = False

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ValueError(f"VO strategy must be one of {', '.join(STRATEGIES)}, got {self.strategy!r}")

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
