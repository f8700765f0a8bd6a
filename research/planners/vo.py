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
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from research.config import VOConfig
from research.maths import velocity_obstacles as vo
from research.planners.base import Diagnostics, Observation, Picture, VODiagnostics

STRATEGIES = ("tg", "mv")


GOAL_RAY = "goal_ray"  # the fallback field of a velocity freed by goal-aware truncation


def for_decision(obs: Observation, cfg: VOConfig) -> tuple[Observation, int]:
    """``obs`` as a VO decision sees it, and how many obstacles it left out:
    without the moving obstacles that no velocity within max_speed reaches
    within ``cfg.moving_horizon`` [s] (VOConfig.moving_horizon: their cone
    truncated there misses RV), and with the moving ones it keeps inflated
    by ``cfg.moving_margin`` [m]. ``obs`` itself when neither rule changes
    anything."""
    velocities = obs.obstacle_velocities
    moving = (velocities[:, 0] != 0.0) | (velocities[:, 1] != 0.0)
    if not moving.any() or (math.isinf(cfg.moving_horizon) and cfg.moving_margin == 0.0):
        return obs, 0
    radii = obs.obstacle_radii + cfg.moving_margin * moving
    keep = np.ones_like(moving)
    if not math.isinf(cfg.moving_horizon):
        reach = vo.reach_times(obs.position, obs.max_speed, obs.radius, obs.obstacle_centers, radii, velocities,
                               cfg.margin)
        keep = ~moving | (reach < cfg.moving_horizon)
    if keep.all() and cfg.moving_margin == 0.0:
        return obs, 0
    kept = replace(obs, obstacle_centers=obs.obstacle_centers[keep], obstacle_radii=radii[keep],
                   obstacle_velocities=velocities[keep], obstacle_groups=obs.obstacle_groups[keep])
    return kept, int(keep.size - np.count_nonzero(keep))


def in_union(v: np.ndarray, obs: Observation, cfg: VOConfig) -> bool:
    """Velocity ``v`` (2,) [m/s] is in the dangerous region of ``obs`` (eq. 3)."""
    return vo.in_union(v, obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii,
                       obs.obstacle_velocities, cfg.margin, cfg.horizon)


def goal_entry_time(v: np.ndarray, obs: Observation) -> float:
    """[s] holding ``v`` (2,) [m/s], when the robot is first within the goal
    tolerance of the goal (0 if it is already; inf if it never is): the
    entry time of the goal's tolerance disc, seen as a static disc the
    robot's centre must enter (``time_to_collision`` with radius 0)."""
    if float(np.hypot(*(obs.position - obs.goal))) <= obs.goal_tolerance:
        return 0.0
    return vo.time_to_collision(v, obs.position, 0.0, obs.goal[None, :], np.array([obs.goal_tolerance]),
                                np.zeros((1, 2)), 0.0)


def collides_before_goal(v: np.ndarray, obs: Observation, cfg: VOConfig, within: float = math.inf) -> bool:
    """Holding ``v`` (2,) [m/s] hits an obstacle (inflated by cfg.margin)
    within ``within`` [s] and the cone horizon; with cfg.goal_truncation,
    only a hit before the robot reaches the goal counts."""
    until = min(within, cfg.horizon)
    if cfg.goal_truncation:
        until = min(until, goal_entry_time(v, obs))
    if until <= 0.0:
        return False
    ttc = vo.time_to_collision(v, obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii,
                               obs.obstacle_velocities, cfg.margin)
    return ttc < until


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


def choose_velocity(obs: Observation, cfg: VOConfig, strategy: str, half_angle: float | None = None
                    ) -> tuple[np.ndarray, VODiagnostics]:
    """One VO decision with the given strategy ("tg" or "mv") and its picture
    (drawn when read). ``half_angle`` [rad]: MV's wedge, cfg.half_angle by
    default.

    The moving obstacles out of reach within cfg.moving_horizon are left out
    first and the others grown by cfg.moving_margin (``for_decision``). With
    cfg.goal_truncation, each cone is cut where a collision could only come
    after the robot has reached the goal
    (``research.maths.velocity_obstacles.fastest_to_goal``). The robot
    stops only on the ray to the goal, so only that ray gains velocities: TG
    takes its fastest one; MV takes it when it is at least as fast as the
    wedge's answer (MV's tie rule prefers the goal direction) or when the
    wedge had none. The diagnostics' ``rules`` hold the rule's inputs."""
    obs, left_out = for_decision(obs, cfg)
    arrays = (obs.position, obs.goal, obs.velocity, obs.max_speed, obs.max_accel, obs.dt, obs.radius,
              obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities)
    if strategy == "tg":
        velocity, fallback, used = vo.to_goal(
            *arrays, horizon=cfg.horizon, margin=cfg.margin, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds
        )
    elif strategy == "mv":
        velocity, fallback, used = vo.max_velocity(
            *arrays, horizon=cfg.horizon, margin=cfg.margin,
            half_angle=cfg.half_angle if half_angle is None else half_angle, widen_step=cfg.widen_step,
            accept_stop=cfg.accept_stop, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds,
        )
    else:
        raise ValueError(f"VO strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    tx, ty = (obs.goal - obs.position).tolist()
    goal_angle = math.atan2(ty, tx) if (tx != 0.0 or ty != 0.0) else 0.0
    rules: dict[str, float] = {}
    if not math.isinf(cfg.moving_horizon):
        rules["cones_left_out"] = float(left_out)
    if cfg.goal_truncation:
        speed = vo.fastest_to_goal(*arrays, margin=cfg.margin, tolerance=obs.goal_tolerance, horizon=cfg.horizon)
        rules["goal_travel"] = max(math.hypot(tx, ty) - obs.goal_tolerance, 0.0)
        rules["goal_ray_speed"] = math.nan if speed is None else speed
        faster = strategy == "tg" or fallback != "none" or \
            (speed is not None and speed >= math.hypot(*velocity.tolist()) - vo.SPEED_TIE_TOLERANCE)
        if speed is not None and speed > 0.0 and faster:
            norm = math.hypot(tx, ty)
            velocity, fallback, used = np.array([speed * tx / norm, speed * ty / norm]), GOAL_RAY, 0.0
    picture = functools.partial(velocity_picture, obs, cfg)
    return velocity, VODiagnostics(picture, goal_angle, used, velocity, fallback, rules)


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
