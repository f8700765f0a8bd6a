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

A wall is one obstacle made of many discs (section 2: a union of discs): its
distance is the distance to its nearest disc, so it repels once, as one
obstacle, whatever the number of discs it was cut into. ``groups`` (N,) gives
each disc its obstacle; groups are contiguous runs, and of equally near discs
of one group the first repels.

Each equation is written once, as a compiled scalar function of one point
(``attraction``, ``repulsion_magnitude``, ``velocity_command``), and
``forces_at`` sums them at one point. Everything else calls these: the
planners at the robot (``field_command``, ``field_command_ttc``, one compiled
call a control step) and IAPF-SA's |F_avg| grid of eq. 17 (``forces``, the
same loop over (P,) points), so the robot and the grid see the same bits.
Which equations apply is a ``FieldLaw``, named by equation number.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from research.config import GainsConfig
from research.maths.velocity_obstacles import _min_collision_time

# Surface distances below this are clamped in eq. 12, whose 1/d^3 growth is
# undefined at contact: [m].
MIN_DISTANCE = 1e-3

# The laws, by the number of their equation.
EQ10, EQ13, EQ14 = 10, 13, 14  # attraction: quadratic (APF), conic, constant (IAPF)
EQ12, EQ15 = 12, 15  # repulsion: Khatib's (APF), exponential (IAPF)


class FieldLaw(NamedTuple):
    """Which attraction and repulsion make the field, and their gains."""

    attraction: int  # EQ10, EQ13 or EQ14
    repulsion: int  # EQ12 or EQ15
    xi: float  # attraction gain [field units per m] for eq. 10, 13; [field units] for eq. 14
    eta: float  # repulsion gain
    d_goal: float  # [m] eq. 13: radius of the quadratic zone around the goal
    d_max: float  # [m] eq. 11-12: influence distance of an obstacle
    length: float  # [m] eq. 15: decay length (1 m: the paper)
    cutoff: float  # [m] eq. 15: no push from obstacles farther than this; inf for none (the paper)


def apf_law(gains: GainsConfig) -> FieldLaw:
    """Traditional APF (section 3.2): eq. 10 + eq. 12."""
    return FieldLaw(EQ10, EQ12, float(gains.xi), float(gains.eta), float(gains.d_goal), float(gains.d_max),
                    float(gains.repulsion_length), math.inf)


def iapf_law(gains: GainsConfig) -> FieldLaw:
    """Improved APF (section 3.3): eq. 13 or 14 (``gains.attraction``) + eq. 15."""
    if gains.attraction not in ("eq13", "eq14"):
        raise ValueError(f"gains.attraction must be 'eq13' or 'eq14', got {gains.attraction!r}")
    cutoff = math.inf if gains.repulsion_cutoff is None else float(gains.repulsion_cutoff)
    return FieldLaw(EQ14 if gains.attraction == "eq14" else EQ13, EQ15, float(gains.xi), float(gains.eta),
                    float(gains.d_goal), float(gains.d_max), float(gains.repulsion_length), cutoff)


def velocity_law(gains: GainsConfig) -> tuple[bool, float]:
    """``velocity_command``'s (unit, gain) for ``gains.velocity_mode``."""
    if gains.velocity_mode not in ("proportional", "unit"):
        raise ValueError(f"gains.velocity_mode must be 'proportional' or 'unit', got {gains.velocity_mode!r}")
    return gains.velocity_mode == "unit", float(gains.velocity_gain)


@njit(cache=True)
def attraction(gx, gy, law):
    """F_att (fx, fy) at the offset (gx, gy) = p_R - p_G [m] from the goal.

    Eq. 10: -xi (p_R - p_G), the gradient of eq. 9 (corrected to
    1/2 xi |p_R - p_G|^2). Eq. 13: the same inside the circle of radius
    d_goal around the goal, -xi d_goal (p_R - p_G) / |p_R - p_G| outside it
    (continuous on the circle). Eq. 14 (corrected to the goal):
    -xi (p_R - p_G) / |p_R - p_G|, of magnitude xi everywhere; zero at the
    goal itself.
    """
    xi = law.xi
    if law.attraction == EQ10:
        return -xi * gx, -xi * gy
    n = math.sqrt(gx * gx + gy * gy)
    if law.attraction == EQ14:
        if n > 0.0:
            return -xi * (gx / n), -xi * (gy / n)
        return -xi * 0.0, -xi * 0.0
    scale = 1.0 if n <= law.d_goal else law.d_goal / (n if n > 0.0 else 1.0)
    return -xi * gx * scale, -xi * gy * scale


@njit(cache=True)
def repulsion_magnitude(d, law):
    """|F_rep| of one obstacle at surface distance d [m]; the force points
    along grad d, the unit vector from the obstacle to the robot.

    Eq. 12 (the gradient of eq. 11, corrected to test d(R, O) <= d_max):
    eta (1/d - 1/d_max) / d^2 for d <= d_max, else 0; d clamped at
    MIN_DISTANCE. Eq. 15: eta exp(-d / length), 0 beyond the cut-off; its
    magnitude is bounded (eta at contact), unlike eq. 12's.
    """
    if law.repulsion == EQ12:
        dc = max(d, MIN_DISTANCE)
        if dc <= law.d_max:
            return law.eta * (1.0 / dc - 1.0 / law.d_max) / (dc * dc)
        return 0.0
    if not d <= law.cutoff:
        return 0.0
    return law.eta * math.exp(d / -law.length)  # = exp(-d / length): negation is exact


@njit(cache=True)
def forces_at(px, py, qx, qy, centers, radii, groups, robot_radius, law):
    """(F_att x, y, F_rep x, y) [field units] at the point (px, py) [m] for
    the goal (qx, qy): eq. 8's two terms, the repulsion summed over
    obstacles in their order, one disc per group (its nearest).

    centers (N, 2) [m], radii (N,) [m], groups (N,) int64; robot_radius [m].
    """
    ax, ay = attraction(px - qx, py - qy, law)
    rx = ry = 0.0
    m = centers.shape[0]
    i = 0
    while i < m:
        dx, dy = px - centers[i, 0], py - centers[i, 1]
        dist = math.sqrt(dx * dx + dy * dy)
        d = dist - radii[i] - robot_radius
        j = i + 1
        while j < m and groups[j] == groups[i]:
            ex, ey = px - centers[j, 0], py - centers[j, 1]
            e = math.sqrt(ex * ex + ey * ey)
            if e - radii[j] - robot_radius < d:
                dx, dy, dist, d = ex, ey, e, e - radii[j] - robot_radius
            j += 1
        mag = repulsion_magnitude(d, law)
        safe = dist + (1.0 if dist == 0.0 else 0.0)  # a disc centred on the point pushes nowhere
        rx += (dx / safe) * mag
        ry += (dy / safe) * mag
        i = j
    return ax, ay, rx, ry


@njit(cache=True)
def velocity_command(fx, fy, max_speed, unit, gain):
    """The velocity (vx, vy) [m/s] a force (fx, fy) commands (the paper
    leaves this open), never faster than max_speed [m/s] and along the
    force. unit False ("proportional"): gain * F [m/s per field unit]
    clipped to max_speed, so the robot slows where forces cancel; unit True:
    max_speed along F (zero when F = 0)."""
    if unit:
        n = math.sqrt(fx * fx + fy * fy)
        if n > 0.0:
            vx, vy = max_speed * (fx / n), max_speed * (fy / n)
        else:
            vx, vy = 0.0, 0.0
    else:
        vx, vy = gain * fx, gain * fy
    speed = math.hypot(vx, vy)
    if speed > max_speed:
        f = max_speed / speed
        return vx * f, vy * f
    return vx, vy


# The entry points below take the FieldLaw spread into its eight scalars
# (call them with ``*law``): numba's dispatcher reads scalars and arrays
# fast, a tuple or ``*args`` slowly.


@njit(cache=True)
def forces(points, goal, centers, radii, groups, robot_radius,
           attraction_eq, repulsion_eq, xi, eta, d_goal, d_max, length, cutoff):
    """``forces_at`` at every point: points (P, 2) [m], goal (2,) [m] ->
    (F_att (P, 2), F_rep (P, 2)) [field units]."""
    law = FieldLaw(attraction_eq, repulsion_eq, xi, eta, d_goal, d_max, length, cutoff)
    n = points.shape[0]
    att, rep = np.empty((n, 2)), np.empty((n, 2))
    for k in range(n):
        att[k, 0], att[k, 1], rep[k, 0], rep[k, 1] = forces_at(
            points[k, 0], points[k, 1], goal[0], goal[1], centers, radii, groups, robot_radius, law)
    return att, rep


@njit(cache=True)
def field_command(px, py, qx, qy, centers, radii, groups, robot_radius, max_speed, unit, gain,
                  attraction_eq, repulsion_eq, xi, eta, d_goal, d_max, length, cutoff):
    """``forces_at`` the robot and the ``velocity_command`` of their sum, in
    one call: (F_att x, y, F_rep x, y, v x, y)."""
    law = FieldLaw(attraction_eq, repulsion_eq, xi, eta, d_goal, d_max, length, cutoff)
    ax, ay, rx, ry = forces_at(px, py, qx, qy, centers, radii, groups, robot_radius, law)
    vx, vy = velocity_command(ax + rx, ay + ry, max_speed, unit, gain)
    return ax, ay, rx, ry, vx, vy


@njit(cache=True)
def field_command_ttc(px, py, qx, qy, centers, radii, groups, velocities, robot_radius, max_speed, unit, gain, margin,
                      attraction_eq, repulsion_eq, xi, eta, d_goal, d_max, length, cutoff):
    """``field_command`` and the earliest time [s] holding its command
    enters an obstacle inflated by ``margin`` [m] (velocities (N, 2) [m/s];
    the horizon ignored; inf if never): research.maths.velocity_obstacles's
    time to collision, in the same call."""
    ax, ay, rx, ry, vx, vy = field_command(px, py, qx, qy, centers, radii, groups, robot_radius, max_speed, unit,
                                           gain, attraction_eq, repulsion_eq, xi, eta, d_goal, d_max, length, cutoff)
    ttc = _min_collision_time(vx, vy, px, py, robot_radius, centers, radii, velocities, margin)
    return ax, ay, rx, ry, vx, vy, ttc


def disc_arrays(centers, radii, groups=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kernels' obstacle inputs: C-contiguous float64 centers (N, 2) and
    radii (N,), int64 groups (N,) (every disc its own obstacle when None);
    the inputs themselves when they already are."""
    c = np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 2)
    r = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
    if groups is None or len(groups) != c.shape[0]:
        g = np.arange(c.shape[0], dtype=np.int64)
    else:
        g = np.ascontiguousarray(groups, dtype=np.int64)
    if r.shape[0] != c.shape[0]:
        raise ValueError(f"centers {c.shape} and radii {r.shape} disagree")
    return c, r, g


def _field(points, goal, centers, radii, robot_radius, law, groups):
    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    c, r, g = disc_arrays(centers, radii, groups)
    return forces(p, np.ascontiguousarray(goal, dtype=np.float64), c, r, g, float(robot_radius), *law)


def apf_forces(points, goal, centers, radii, robot_radius: float, gains: GainsConfig, groups=None):
    """Traditional APF (eq. 10 + eq. 12) at points (P, 2) [m]: (F_att, F_rep), each (P, 2)."""
    return _field(points, goal, centers, radii, robot_radius, apf_law(gains), groups)


def iapf_forces(points, goal, centers, radii, robot_radius: float, gains: GainsConfig, groups=None):
    """Improved APF (eq. 13 or 14, + eq. 15) at points (P, 2) [m]: (F_att, F_rep), each (P, 2)."""
    return _field(points, goal, centers, radii, robot_radius, iapf_law(gains), groups)


def force_to_velocity(force, max_speed: float, gains: GainsConfig) -> np.ndarray:
    """``velocity_command`` of a force (2,) for ``gains.velocity_mode``: (2,) [m/s]."""
    unit, gain = velocity_law(gains)
    return np.array(velocity_command(float(force[0]), float(force[1]), float(max_speed), unit, gain))


# What ``warm_up`` can call, by name: the planners' field at the robot, and
# the field at many points (IAPF-SA's grid).
WARM_UP_PARTS = ("field", "forces")


def warm_up(parts=WARM_UP_PARTS) -> None:
    """Call the compiled entry points named by ``parts`` (all by default)
    once, on two discs of its own: numba loads their machine code from its
    on-disk cache (or compiles it, on a fresh checkout) here instead of in
    the first step that needs it."""
    c, r, g = disc_arrays(np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([0.3, 0.3]), np.array([0, 0]))
    u = np.zeros_like(c)
    goal = np.array([2.0, 2.0])
    for law in (apf_law(GainsConfig()), iapf_law(GainsConfig())):
        if "forces" in parts:
            forces(np.zeros((1, 2)), goal, c, r, g, 0.2, *law)
        if "field" in parts:
            field_command(0.0, 0.0, 2.0, 2.0, c, r, g, 0.2, 1.0, False, 1.0, *law)
            field_command_ttc(0.0, 0.0, 2.0, 2.0, c, r, g, u, 0.2, 1.0, False, 1.0, 0.0, *law)
