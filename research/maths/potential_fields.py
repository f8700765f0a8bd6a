"""Artificial Potential Fields: Khatib's traditional APF and the Improved APF.

References: O. Khatib, "Real-time obstacle avoidance for manipulators and
mobile robots", IJRR 1986; the paper, section 3 (eq. 7-15). Printing errors
of the paper corrected here (see READING-NOTES.md):
- eq. 9 is the half *squared* distance, so that eq. 10 is its gradient;
- eq. 11-12 test the distance to the *obstacle*, d(R, O) <= d_max;
- eq. 14 attracts towards the *goal* p_G (the paper prints p_O);
- eq. 15 gets a gain eta and an optional cut-off (eta = 1, none: the paper).

The paper treats the robot as a point; here every obstacle is inflated by the
robot radius, so "distance to the obstacle" is the surface-to-surface distance
d = |p_R - p_O| - r_O - r_R.

The force functions are vectorised over query points, (P, 2) -> (P, 2), so the
same code serves one control step and SA's |F_avg| grid.
"""

from __future__ import annotations

import math

import numpy as np

from research.config import GainsConfig
from research.world.geometry import unit
from research.planners.base import Forces, Observation

# Surface distances below this are clamped in eq. 12, whose 1/d^3 growth is
# undefined at contact: [m].
MIN_DISTANCE = 1e-3


def _offsets(points: np.ndarray, centers: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(P, N, 2) offsets p - c and their (P, N) lengths."""
    diff = points[:, None, :] - centers[None, :, :]
    return diff, np.sqrt(np.sum(diff * diff, axis=-1))


def nearest_in_group(d: np.ndarray, groups: np.ndarray | None) -> np.ndarray | None:
    """Mask (P, N) of the disc nearest to each point within each group.

    A wall is one obstacle made of many discs (section 2: a union of discs);
    its distance is the distance to its nearest disc, so it repels once, as
    one obstacle, whatever the number of discs it was cut into. ``groups``
    (N,) are contiguous runs of ids; None or all-distinct means every disc is
    its own obstacle (returns None: no masking needed). Ties go to the first.
    """
    if groups is None or groups.size == 0 or np.count_nonzero(groups[1:] == groups[:-1]) == 0:
        return None
    starts = np.flatnonzero(np.r_[True, np.diff(groups) != 0])
    run = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, groups.size]))
    group_min = np.minimum.reduceat(d, starts, axis=1)
    mask = d <= group_min[:, run]
    count = np.cumsum(mask, axis=1)
    before = np.where(starts > 0, count[:, np.maximum(starts - 1, 0)], 0)
    return mask & (count - before[:, run] == 1)


def _sum_over_obstacles(mag: np.ndarray, diff: np.ndarray, d: np.ndarray, groups) -> np.ndarray:
    """Sum magnitude (P, N) times the unit offset (P, N, 2), one disc per group."""
    mask = nearest_in_group(d, groups)
    if mask is not None:
        mag = np.where(mask, mag, 0.0)
    return np.sum(mag[..., None] * unit(diff), axis=1)


def attraction_quadratic(points: np.ndarray, goal: np.ndarray, xi: float) -> np.ndarray:
    """Eq. 10: F_att = -xi (p_R - p_G), the gradient of eq. 9 (corrected to the
    half squared distance). points (P, 2) -> (P, 2)."""
    return -xi * (points - goal)


def attraction_conic(points: np.ndarray, goal: np.ndarray, xi: float, d: float) -> np.ndarray:
    """Eq. 13: -xi (p_R - p_G) inside the circle of radius d around the goal,
    -xi d (p_R - p_G) / |p_R - p_G| outside it (continuous at |p_R - p_G| = d)."""
    diff = points - goal
    dist = np.sqrt(np.sum(diff * diff, axis=-1, keepdims=True))
    scale = np.where(dist <= d, 1.0, d / np.where(dist > 0.0, dist, 1.0))
    return -xi * diff * scale


def attraction_constant(points: np.ndarray, goal: np.ndarray, xi: float) -> np.ndarray:
    """Eq. 14 (corrected to the goal): F_att = -xi (p_R - p_G) / |p_R - p_G|,
    of magnitude xi everywhere; zero at the goal itself."""
    return -xi * unit(points - goal)


def repulsion_khatib(
    points: np.ndarray,
    centers: np.ndarray,
    radii: np.ndarray,
    robot_radius: float,
    eta: float,
    d_max: float,
    groups: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 11-12 summed over obstacles: eta (1/d - 1/d_max) (1/d^2) grad d for
    d = d(R, O) <= d_max, else 0. grad d is the unit vector from the obstacle
    to the robot. d is clamped at MIN_DISTANCE. points (P, 2) -> (P, 2)."""
    diff, dist = _offsets(points, centers)
    d = dist - radii[None, :] - robot_radius
    dc = np.maximum(d, MIN_DISTANCE)
    mag = np.where(dc <= d_max, eta * (1.0 / dc - 1.0 / d_max) / (dc * dc), 0.0)
    return _sum_over_obstacles(mag, diff, d, groups)


def repulsion_exponential(
    points: np.ndarray,
    centers: np.ndarray,
    radii: np.ndarray,
    robot_radius: float,
    eta: float = 1.0,
    length: float = 1.0,
    cutoff: float | None = None,
    groups: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 15 summed over obstacles: eta exp(-(|p_R - p_O| - r_O) / length)
    times the unit vector from the obstacle to the robot, with r_O inflated by
    the robot radius. eta = 1, length = 1 m and no cut-off is the paper's form;
    with a cut-off, obstacles whose surface is farther than it exert nothing.
    Its magnitude is bounded (eta at contact), unlike eq. 12. (P, 2) -> (P, 2)."""
    diff, dist = _offsets(points, centers)
    d = dist - radii[None, :] - robot_radius
    mag = eta * np.exp(-d / length)
    if cutoff is not None:
        mag = np.where(d <= cutoff, mag, 0.0)
    return _sum_over_obstacles(mag, diff, d, groups)


def apf_forces(points: np.ndarray, goal, centers, radii, robot_radius: float, gains: GainsConfig, groups=None):
    """Traditional APF (eq. 10 + eq. 12): (F_att, F_rep), each (P, 2)."""
    return (
        attraction_quadratic(points, goal, gains.xi),
        repulsion_khatib(points, centers, radii, robot_radius, gains.eta, gains.d_max, groups),
    )


def iapf_forces(points: np.ndarray, goal, centers, radii, robot_radius: float, gains: GainsConfig, groups=None):
    """Improved APF (eq. 13 or 14, + eq. 15): (F_att, F_rep), each (P, 2)."""
    if gains.attraction == "eq14":
        att = attraction_constant(points, goal, gains.xi)
    elif gains.attraction == "eq13":
        att = attraction_conic(points, goal, gains.xi, gains.d_goal)
    else:
        raise ValueError(f"gains.attraction must be 'eq13' or 'eq14', got {gains.attraction!r}")
    rep = repulsion_exponential(
        points, centers, radii, robot_radius, gains.eta, gains.repulsion_length, gains.repulsion_cutoff, groups
    )
    return att, rep


def force_to_velocity(force: np.ndarray, max_speed: float, gains: GainsConfig) -> np.ndarray:
    """The velocity command of a force (2,) -> (2,) [m/s] (the paper leaves this
    open). "proportional": velocity_gain * F clipped to max_speed, so the robot
    slows where forces cancel; "unit": max_speed along F (zero when F = 0)."""
    if gains.velocity_mode == "proportional":
        v = gains.velocity_gain * force
    elif gains.velocity_mode == "unit":
        v = max_speed * unit(force)
    else:
        raise ValueError(f"gains.velocity_mode must be 'proportional' or 'unit', got {gains.velocity_mode!r}")
    speed = float(np.hypot(v[0], v[1]))
    return v * (max_speed / speed) if speed > max_speed else v


def _iapf_at_robot(obs: Observation, gains: GainsConfig) -> tuple[float, float, float, float]:
    """``iapf_forces`` at the single point obs.position, as (F_att x, y,
    F_rep x, y) [field units]: the same floating-point operations in the
    same order (so the same bits), without the (P, N, 2) broadcasting and
    the small-array calls that dominate one control step."""
    px, py = obs.position.tolist()
    qx, qy = obs.goal.tolist()
    gx, gy = px - qx, py - qy
    if gains.attraction == "eq14":
        n = math.sqrt(gx * gx + gy * gy)
        ax, ay = (-gains.xi * (gx / n), -gains.xi * (gy / n)) if n > 0.0 else (-gains.xi * 0.0, -gains.xi * 0.0)
    elif gains.attraction == "eq13":
        n = math.sqrt(gx * gx + gy * gy)
        scale = 1.0 if n <= gains.d_goal else gains.d_goal / (n if n > 0.0 else 1.0)
        ax, ay = -gains.xi * gx * scale, -gains.xi * gy * scale
    else:
        raise ValueError(f"gains.attraction must be 'eq13' or 'eq14', got {gains.attraction!r}")
    if obs.obstacle_centers.shape[0] == 0:
        return ax, ay, 0.0, 0.0
    dx, dy, dist, d = _offsets_at_robot(px, py, obs)
    mag = np.exp(d / -gains.repulsion_length)  # = exp(-d / length), negation being exact
    if gains.eta != 1.0:
        mag = gains.eta * mag
    if gains.repulsion_cutoff is not None:
        mag = np.where(d <= gains.repulsion_cutoff, mag, 0.0)
    return (ax, ay, *_sum_at_robot(mag, dx, dy, dist, d, obs.obstacle_groups))


def _apf_at_robot(obs: Observation, gains: GainsConfig) -> tuple[float, float, float, float]:
    """``apf_forces`` (eq. 10 + eq. 12) at the single point obs.position,
    as ``_iapf_at_robot``: the same bits, on (N,) arrays (at N = 10000 the
    (1, N, 2) broadcasting took 0.8 ms a step)."""
    px, py = obs.position.tolist()
    qx, qy = obs.goal.tolist()
    ax, ay = -gains.xi * (px - qx), -gains.xi * (py - qy)
    if obs.obstacle_centers.shape[0] == 0:
        return ax, ay, 0.0, 0.0
    dx, dy, dist, d = _offsets_at_robot(px, py, obs)
    dc = np.maximum(d, MIN_DISTANCE)
    mag = np.where(dc <= gains.d_max, gains.eta * (1.0 / dc - 1.0 / gains.d_max) / (dc * dc), 0.0)
    return (ax, ay, *_sum_at_robot(mag, dx, dy, dist, d, obs.obstacle_groups))


def _offsets_at_robot(px: float, py: float, obs: Observation):
    """``_offsets`` and the surface distance d(R, O) for the one point (px, py): (N,) arrays."""
    centers = obs.obstacle_centers
    dx, dy = px - centers[:, 0], py - centers[:, 1]
    dist = np.sqrt(dx * dx + dy * dy)
    return dx, dy, dist, dist - obs.obstacle_radii - obs.radius


def _sum_at_robot(mag, dx, dy, dist, d, groups) -> tuple[float, float]:
    """``_sum_over_obstacles`` for one point, the same bits."""
    mask = nearest_in_group(d[None, :], groups)
    if mask is not None:
        mag = np.where(mask[0], mag, 0.0)
    # unit(diff): a zero offset divided by 1 is the zero fallback.
    safe = dist + (dist == 0.0)
    ux, uy = dx / safe, dy / safe
    ux *= mag
    uy *= mag
    # np.sum over the obstacle axis adds the rows in order: accumulate's last.
    return float(np.add.accumulate(ux)[-1]), float(np.add.accumulate(uy)[-1])


def _command(fx: float, fy: float, max_speed: float, gains: GainsConfig) -> np.ndarray:
    """``force_to_velocity`` of the force (fx, fy), same bits, scalar arithmetic."""
    if gains.velocity_mode != "proportional":
        return force_to_velocity(np.array([fx, fy]), max_speed, gains)
    k = gains.velocity_gain
    vx, vy = k * fx, k * fy
    # hypot only where the squared speed cannot tell: it alone decides the clip.
    if vx * vx + vy * vy <= max_speed * max_speed * (1.0 - 1e-9):
        return np.array([vx, vy])
    speed = float(np.hypot(vx, vy))
    if speed > max_speed:
        f = max_speed / speed
        return np.array([vx * f, vy * f])
    return np.array([vx, vy])


def field_step(obs: Observation, gains: GainsConfig, forces_fn=iapf_forces) -> tuple[np.ndarray, Forces]:
    """The forces at the robot (eq. 8) and the velocity command they give."""
    at_robot = {iapf_forces: _iapf_at_robot, apf_forces: _apf_at_robot}.get(forces_fn)
    if at_robot is not None:
        ax, ay, rx, ry = at_robot(obs, gains)
        forces = Forces(attractive=np.array([ax, ay]), repulsive=np.array([rx, ry]))
        return _command(ax + rx, ay + ry, obs.max_speed, gains), forces
    att, rep = forces_fn(
        obs.position[None, :], obs.goal, obs.obstacle_centers, obs.obstacle_radii, obs.radius, gains,
        obs.obstacle_groups,
    )
    forces = Forces(attractive=att[0], repulsive=rep[0])
    return force_to_velocity(forces.total, obs.max_speed, gains), forces
