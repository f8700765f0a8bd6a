"""Velocity Obstacle planners: To Goal (TG, 2.3.1) and Maximum Velocity (MV, 2.3.2).

Reference: P. Fiorini and Z. Shiller, "Motion planning in dynamic environments
using velocity obstacles", IJRR 1998; the paper, section 2. The geometry
(eq. 1-4) lives in ``research.maths.vo_numpy``; this module turns it into
planners and into the velocity-space diagnostics of the log. TG and MV run
on the backend ``VOConfig.backend`` names: that reference, or the same
decisions compiled (``research.maths.velocity_obstacles``, imported only when asked for);
the diagnostics are drawn by the same backend, and only when read.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import ModuleType
from typing import ClassVar

import numpy as np

from research.maths import vo_numpy as vo
from research.config import VOConfig
from research.planners.backend import use_numba
from research.planners.base import Diagnostics, Observation, Picture, VODiagnostics

def compiled_backend(cfg: VOConfig) -> ModuleType | None:
    """The module that runs TG and MV for ``cfg.backend``: research.maths.velocity_obstacles, or
    None for the numpy reference; "auto" is numba when installed. Imported
    here only, so runs of planners without compiled code never import numba."""
    if not use_numba(cfg.backend, "planner.vo.backend"):
        return None
    return _vo_compiled()


@functools.cache
def _vo_compiled() -> ModuleType:
    from research.maths import velocity_obstacles as vo_compiled

    return vo_compiled


def observation_cones(obs: Observation, cfg: VOConfig) -> "vo.Cones":
    """The VO of every obstacle seen from the robot (eq. 1-2)."""
    return vo.velocity_obstacles(
        obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities,
        horizon=cfg.horizon, margin=cfg.margin,
    )


def velocity_picture(obs: Observation, cfg: VOConfig, cones: "vo.Cones | None" = None) -> Picture:
    """The cones (apex, left and right edge directions) and the sampled RAV
    (eq. 4) of one observation, as the log draws them: by the backend that
    made the decision (research.maths.velocity_obstacles.picture when the caller has no
    cones and the backend is numba, else the reference)."""
    compiled = compiled_backend(cfg) if cones is None else None
    if compiled is not None:
        return compiled.picture(
            obs.position, obs.velocity, obs.max_speed, obs.max_accel, obs.dt, obs.radius, obs.obstacle_centers,
            obs.obstacle_radii, obs.obstacle_velocities, horizon=cfg.horizon, margin=cfg.margin,
            n_headings=cfg.n_headings, n_speeds=cfg.n_speeds,
        )
    if cones is None:
        cones = observation_cones(obs, cfg)
    samples = vo.reachable_velocity_samples(
        obs.velocity, obs.max_speed, obs.max_accel, obs.dt, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds
    )
    edges = cones.edge_directions()
    return cones.apex, edges[:, 0], edges[:, 1], vo.rav_samples(samples, cones)


def choose_velocity(
    obs: Observation, cfg: VOConfig, strategy: str, cones: "vo.Cones | None" = None
) -> tuple[np.ndarray, VODiagnostics]:
    """One VO decision with the given strategy ("tg" or "mv") and its picture
    (drawn when read). ``cones``: this observation's cones, if the caller has
    built them already."""
    if strategy not in ("tg", "mv"):
        raise ValueError(f"VO strategy must be 'tg' or 'mv', got {strategy!r}")
    compiled = compiled_backend(cfg)
    if compiled is not None:
        arrays = (obs.position, obs.goal, obs.velocity, obs.max_speed, obs.max_accel, obs.dt, obs.radius,
                  obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities)
        if strategy == "tg":
            velocity, fallback, half_angle = compiled.to_goal(
                *arrays, horizon=cfg.horizon, margin=cfg.margin, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds
            )
        else:
            velocity, fallback, half_angle = compiled.max_velocity(
                *arrays, horizon=cfg.horizon, margin=cfg.margin, half_angle=cfg.half_angle,
                widen_step=cfg.widen_step, accept_stop=cfg.accept_stop, n_headings=cfg.n_headings,
                n_speeds=cfg.n_speeds,
            )
    else:
        if cones is None:
            cones = observation_cones(obs, cfg)
        args = (obs.position, obs.goal, obs.velocity, obs.max_speed, obs.max_accel, obs.dt, cones)
        if strategy == "tg":
            choice = vo.to_goal(*args, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds)
        else:
            choice = vo.max_velocity(
                *args, half_angle=cfg.half_angle, widen_step=cfg.widen_step, accept_stop=cfg.accept_stop,
                n_headings=cfg.n_headings, n_speeds=cfg.n_speeds,
            )
        velocity, fallback, half_angle = choice.velocity, choice.fallback, float(choice.half_angle_used)
    tx, ty = (obs.goal - obs.position).tolist()
    goal_angle = math.atan2(ty, tx) if (tx != 0.0 or ty != 0.0) else 0.0
    picture = functools.partial(velocity_picture, obs, cfg, cones)
    return velocity, VODiagnostics(picture, goal_angle, half_angle, velocity, fallback)


@dataclass(frozen=True)
class VOPlanner:
    """A pure VO planner: every step picks a velocity from RAV (eq. 4)."""

    cfg: VOConfig
    strategy: str  # "tg" or "mv"
    can_escape: ClassVar[bool] = False

    def __post_init__(self) -> None:
        # A wrong backend, or numba missing, stops before the episode.
        compiled_backend(self.cfg)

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
