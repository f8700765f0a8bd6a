"""Dynamic Window Approach (DWA), holonomic variant: a baseline.

Reference: D. Fox, W. Burgard and S. Thrun, "The dynamic window approach to
collision avoidance", IEEE Robotics & Automation Magazine 4(1), 1997.

Fox et al. search the (v, omega) pairs of a synchro-drive robot, each held on
a circular arc. Adapted to our holonomic, first-order robot:

- Search space (their V_s and V_d): the dynamic window is the set of
  velocities reachable in one control period, |v - v_now| <= max_accel dt and
  |v| <= max_speed, the RV of the VO planners (the paper's eq. 4). It is
  sampled on the same polar grid (``vo.reachable_velocity_samples``), and
  contact times are VO's collision times (``vo.entry_times``).
- Trajectories: the arcs become straight lines. A candidate v is held over the
  prediction horizon while every obstacle keeps its known constant velocity.
- Admissible velocities (their V_a): Fox et al. admit v when the robot can
  stop before the nearest obstacle on its arc, v <= sqrt(2 dist(v) a). Here,
  against a static disc: the first contact on v's line comes later than
  dt + |v| / (2a) (hold v for one period, then brake to rest on the same line
  over |v|^2 / (2a)). Against a moving disc braking does not help (it keeps
  coming), so v must make no contact within the whole rollout, ``horizon``
  long: the truncated velocity obstacle of the VO planners. (Even so, a
  moving disc can hit a robot whose every velocity is inadmissible: no
  reactive method of this kind guarantees otherwise.) A rollout ends earlier
  where the episode does: when the line enters the goal tolerance disc (a
  robot that has reached its goal stops there); otherwise a goal within a
  horizon of a moving disc's path makes the velocities aimed at it
  inadmissible.
- Objective (their G = alpha heading + beta dist + gamma vel): ``w_heading``
  times the progress towards the goal in one control period as a fraction of
  the most possible (Eq. H below), plus ``w_clearance`` times the least
  surface distance along the rollout, capped at ``clearance_cap`` and divided
  by it, plus ``w_speed`` times |v| / max_speed. Fox et al. also smooth the
  three terms over the window; we do not (the window is a single, small disc).
- No admissible velocity: ``fallback`` "max_ttc" takes the window velocity
  whose first contact is latest; "stop" brakes (the window velocity closest
  to zero), the literal reading of Fox et al. Among static discs alone this
  needs contact or a start already too fast: the braking velocity, always a
  candidate, stays admissible after an admissible step (the distance left,
  more than |v|^2 / (2a), exceeds what braking from |v| - a dt needs,
  (|v|^2 - (a dt)^2) / (2a)).

    (H)  heading(v) = (|p - g| - |p + v dt - g|) / (max_speed dt)   in [-1, 1]

Far from the goal H is v . g_hat / max_speed; within one step of the goal it
prefers landing on it to overshooting.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from research.config import ConfigError, DWAConfig
from research.maths import velocity_obstacles as vo
from research.planners.base import Diagnostics, Observation, Picture, VODiagnostics

FALLBACKS = ("max_ttc", "stop")


def _relative(samples: np.ndarray, rel_start: np.ndarray, velocities: np.ndarray):
    """Components of w = v_k - u_i (K, N) and the products a = |w|^2,
    b = x0 . w, x0 x w (K, N) of the relative motion x0_i + t w. Kept as
    separate x and y arrays: numpy reduces a trailing axis of length 2 slowly."""
    wx = samples[:, :1] - velocities[None, :, 0]
    wy = samples[:, 1:] - velocities[None, :, 1]
    x0x, x0y = rel_start[None, :, 0], rel_start[None, :, 1]
    return wx, wy, wx * wx + wy * wy, x0x * wx + x0y * wy, x0x * wy - x0y * wx


def contact_times(
    samples: np.ndarray, rel_start: np.ndarray, velocities: np.ndarray, combined: np.ndarray
) -> np.ndarray:
    """Earliest time of contact of every candidate with every disc [s].

    samples: (K, 2) [m/s] robot velocities v_k. rel_start: (N, 2) [m]
    x0_i = p - c_i. velocities: (N, 2) [m/s] u_i. combined: (N,) [m]
    R_i = r_i + r_R (+ margin). Returns (K, N): the smallest t >= 0 with
    |x0_i + t (v_k - u_i)| < R_i; 0 when already inside and moving deeper, inf
    when never (grazing does not count).
    """
    _, _, a, b, cross = _relative(samples, rel_start, velocities)
    gap = rel_start[:, 0] ** 2 + rel_start[:, 1] ** 2 - combined * combined
    return vo.entry_times(a, b, cross, gap, combined)


def rollouts(
    samples: np.ndarray, rel_start: np.ndarray, velocities: np.ndarray, combined: np.ndarray, duration: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Every candidate held for its rollout against every disc.

    Shapes as ``contact_times``; duration: (K,) [s] length of each rollout.
    Returns (contact (K, N) [s], clearance (K,) [m]): ``contact_times``, and
    the least surface distance min over i and s in [0, duration_k] of
    |x0_i + s (v_k - u_i)| - R_i (negative = overlap; inf without discs).
    """
    k = samples.shape[0]
    if rel_start.shape[0] == 0:
        return np.full((k, 0), np.inf), np.full(k, np.inf)
    wx, wy, a, b, cross = _relative(samples, rel_start, velocities)
    gap = rel_start[:, 0] ** 2 + rel_start[:, 1] ** 2 - combined * combined
    contact = vo.entry_times(a, b, cross, gap, combined)
    s = np.clip(-b / np.where(a > 0.0, a, np.inf), 0.0, duration[:, None])  # closest approach
    cx = rel_start[None, :, 0] + s * wx
    cy = rel_start[None, :, 1] + s * wy
    return contact, np.min(np.sqrt(cx * cx + cy * cy) - combined, axis=1)


def required_time(
    speed: np.ndarray, moving: np.ndarray, duration: np.ndarray, max_accel: float, dt: float
) -> np.ndarray:
    """How long each candidate must stay clear of each disc to be admissible
    [s]: (K, N) from speed (K,) [m/s], moving (N,) bool, duration (K,) [s].

    A static disc: dt + |v| / (2 a), Fox et al.'s admissibility (the robot
    holds v for one period, then brakes to rest over |v|^2 / (2 a) on the same
    line, so it stops before the contact point). A moving disc: the whole
    rollout, since braking does not stop it from coming. Never beyond the
    rollout's duration (which ends at the goal)."""
    brake = dt + speed / (2.0 * max_accel) if max_accel > 0.0 else np.full_like(speed, np.inf)
    static_need = np.minimum(brake, duration)
    return np.where(moving[None, :], duration[:, None], static_need[:, None])


def heading_progress(samples: np.ndarray, position: np.ndarray, goal: np.ndarray, max_speed: float, dt: float) -> np.ndarray:
    """Eq. H: progress towards the goal in one control period, as a fraction
    of max_speed dt: (K,) in [-1, 1]."""
    d0 = math.hypot(*(position - goal))
    ahead = position + samples * dt - goal
    scale = max_speed * dt
    return (d0 - np.hypot(ahead[:, 0], ahead[:, 1])) / (scale if scale > 0.0 else 1.0)


def braking_velocity(velocity: np.ndarray, max_accel: float, dt: float) -> np.ndarray:
    """The window's velocity closest to zero: v shortened by max_accel dt,
    or 0 (2,) [m/s]. A candidate always (module docstring)."""
    speed = math.hypot(velocity[0], velocity[1])
    reach = max_accel * dt
    return np.zeros(2) if speed <= reach else velocity * ((speed - reach) / speed)


@dataclass(frozen=True)
class DWAChoice:
    """One DWA decision. samples (K, 2) [m/s]; admissible (K,) bool; score (K,)
    (-inf where not admissible); first_contact (K,) [s]; velocity (2,) [m/s];
    fallback: "none", "max_ttc" or "stop"."""

    samples: np.ndarray
    admissible: np.ndarray
    score: np.ndarray
    first_contact: np.ndarray
    velocity: np.ndarray
    fallback: str


def dwa_choice(obs: Observation, cfg: DWAConfig) -> DWAChoice:
    """Search the dynamic window and return the best admissible velocity."""
    samples = np.vstack([
        vo.reachable_velocity_samples(
            obs.velocity, obs.max_speed, obs.max_accel, obs.dt, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds
        ),
        braking_velocity(obs.velocity, obs.max_accel, obs.dt)[None, :],
    ])
    horizon = cfg.horizon
    # the rollout ends where the line enters the goal disc (the episode ends there)
    to_goal = contact_times(samples, (obs.position - obs.goal)[None, :], np.zeros((1, 2)), np.array([obs.goal_tolerance]))
    duration = np.minimum(horizon, to_goal[:, 0])

    # Only discs within reach can be touched or score below the cap: a disc
    # whose surface is farther than (max_speed + |u_i|) T + cap changes nothing.
    rel_start = obs.position - obs.obstacle_centers
    combined = obs.obstacle_radii + obs.radius + cfg.margin
    u = obs.obstacle_velocities
    reach = (obs.max_speed + np.hypot(u[:, 0], u[:, 1])) * horizon + cfg.clearance_cap
    near = np.hypot(rel_start[:, 0], rel_start[:, 1]) - combined < reach
    rel_start, combined, u = rel_start[near], combined[near], u[near]
    contact, clearance = rollouts(samples, rel_start, u, combined, duration)
    speed = np.hypot(samples[:, 0], samples[:, 1])
    moving = np.any(u != 0.0, axis=1)
    admissible = np.all(contact > required_time(speed, moving, duration, obs.max_accel, obs.dt), axis=1)
    first = np.min(contact, axis=1, initial=np.inf)
    clear_term = np.clip(clearance, 0.0, cfg.clearance_cap) / cfg.clearance_cap
    heading = heading_progress(samples, obs.position, obs.goal, obs.max_speed, obs.dt)
    objective = cfg.w_heading * heading + cfg.w_clearance * clear_term + cfg.w_speed * speed / obs.max_speed
    score = np.where(admissible, objective, -np.inf)

    if admissible.any():
        k, fallback = int(np.argmax(score)), "none"
    elif cfg.fallback == "max_ttc":
        # latest first contact; among equals, the best objective
        k, fallback = int(np.argmax(np.where(first >= np.max(first), objective, -np.inf))), "max_ttc"
    else:
        k, fallback = int(np.argmin(speed)), "stop"
    velocity = samples[k].copy()
    # the grid's extra points (v_now, 0) are kept within rounding of RV: never above max_speed
    s = float(np.hypot(*velocity))
    if s > obs.max_speed:
        velocity *= obs.max_speed / s
    return DWAChoice(samples, admissible, score, first, velocity, fallback)


def picture(obs: Observation, cfg: DWAConfig, choice: DWAChoice) -> Picture:
    """The velocity-space picture of the VO planners, drawn when read: the
    cones (DWA's collision set of a moving disc; of a static one it excludes
    only the part it cannot brake from in time), and as "rav" the admissible
    window samples."""
    apex, left, right = vo.cone_edges(obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii,
                                      obs.obstacle_velocities, cfg.margin)
    return apex, left, right, choice.samples[choice.admissible]


def check_config(cfg: DWAConfig) -> None:
    """Values DWA cannot run with, as ConfigErrors naming the field."""
    for name in ("horizon", "clearance_cap"):
        value = getattr(cfg, name)
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigError(f"planner.dwa.{name} must be a finite number > 0, got {value}")
    for name in ("n_headings", "n_speeds"):
        if getattr(cfg, name) < 1:
            raise ConfigError(f"planner.dwa.{name} must be >= 1, got {getattr(cfg, name)}")
    for name in ("w_heading", "w_clearance", "w_speed", "margin"):
        if getattr(cfg, name) < 0.0:
            raise ConfigError(f"planner.dwa.{name} must be >= 0, got {getattr(cfg, name)}")
    if cfg.fallback not in FALLBACKS:
        raise ConfigError(f"planner.dwa.fallback must be one of {', '.join(FALLBACKS)}, got {cfg.fallback!r}")


@dataclass(frozen=True)
class DWA:
    """The holonomic Dynamic Window Approach; stateless between steps."""

    cfg: DWAConfig
    name: ClassVar[str] = "dwa"
    modes: ClassVar[tuple[str, ...]] = ("dwa",)
    can_escape: ClassVar[bool] = False

    def __post_init__(self) -> None:
        check_config(self.cfg)

    def reset(self, obs: Observation, rng: np.random.Generator) -> None:
        return None

    def step(self, obs: Observation, state: None):
        choice = dwa_choice(obs, self.cfg)
        to_goal = obs.goal - obs.position
        diag = VODiagnostics(
            functools.partial(picture, obs, self.cfg, choice),
            goal_angle=math.atan2(to_goal[1], to_goal[0]) if np.any(to_goal) else 0.0,
            half_angle=0.0,  # no wedge: the drawn "wedge" is the goal direction
            chosen=choice.velocity,
            fallback=choice.fallback,
        )
        return choice.velocity, None, Diagnostics("dwa", choice.velocity, vo=diag)
