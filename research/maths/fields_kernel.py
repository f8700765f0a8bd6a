"""The Improved APF force at the robot (section 3.3: eq. 13 or 14, plus eq. 15)
compiled with numba, for IAPF-MVVO and the ``iapf`` planner on the compiled
backend (``planner.vo.backend``, ``planner.backend``).

``research.maths.potential_fields._iapf_at_robot`` is the reference (numpy, what
``planner.backend=numpy`` runs). IAPF-MVVO needs IAPF's command at every
step, in MVVO mode too (its switching rules test it), and there the numpy
field is a third of the step at N = 100 (about 12 us of small-array calls);
compiled it is one call of about 2 us, and the ``iapf`` step 5.6-6.0 us
instead of 13-20 (docs/performance.md, runs 21-26). Same formulas, same order of the sum
over obstacles (one disc per group: the nearest, the first of equal ones);
``exp`` comes from LLVM's libm instead of numpy's, so forces agree to a few
ulps, not bit for bit (tests/test_vo_compiled.py compares them).

Imported only by research.planners.iapf_mvvo and research.planners.apf when
their backend resolves to numba; compiled on first use and cached on disk like research.maths.velocity_obstacles.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from research.config import GainsConfig
from research.maths.potential_fields import _command
from research.planners.base import Forces, Observation
from research.maths.velocity_obstacles import _min_collision_time, _obstacles


@njit(cache=True)
def _iapf_at_robot(px, py, qx, qy, centers, radii, groups, robot_radius, xi, eta, eq14, d_goal, length,
                   cutoff):
    """(F_att x, y, F_rep x, y) [field units] at the robot (px, py), goal
    (qx, qy); ``cutoff`` inf for none."""
    gx, gy = px - qx, py - qy
    n = math.sqrt(gx * gx + gy * gy)
    if eq14:  # eq. 14: magnitude xi towards the goal; zero at the goal
        if n > 0.0:
            ax, ay = -xi * (gx / n), -xi * (gy / n)
        else:
            ax, ay = -xi * 0.0, -xi * 0.0
    else:  # eq. 13: linear inside the circle of radius d_goal, conic outside
        scale = 1.0 if n <= d_goal else d_goal / (n if n > 0.0 else 1.0)
        ax, ay = -xi * gx * scale, -xi * gy * scale
    rx = ry = 0.0
    m = centers.shape[0]
    i = 0
    while i < m:
        # The run of discs of one group (a wall): only its nearest repels.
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
        mag = math.exp(d / -length)  # eq. 15
        if eta != 1.0:
            mag = eta * mag
        if not d <= cutoff:
            mag = 0.0
        safe = dist + (1.0 if dist == 0.0 else 0.0)
        rx += (dx / safe) * mag
        ry += (dy / safe) * mag
        i = j
    return ax, ay, rx, ry


@njit(cache=True)
def _proportional_command(fx, fy, max_speed, gain):
    """``research.maths.potential_fields._command`` for velocity_mode "proportional":
    gain * F, clipped to max_speed (hypot only where the squared speed cannot
    tell, as there)."""
    vx, vy = gain * fx, gain * fy
    if vx * vx + vy * vy <= max_speed * max_speed * (1.0 - 1e-9):
        return vx, vy
    speed = math.hypot(vx, vy)
    if speed > max_speed:
        f = max_speed / speed
        return vx * f, vy * f
    return vx, vy


@njit(cache=True)
def _field_command_ttc(px, py, qx, qy, centers, radii, groups, velocities, robot_radius, xi, eta, eq14, d_goal,
                       length, cutoff, max_speed, gain, margin):
    """Forces, the proportional command, and that command's earliest entry
    into an inflated disc [s] (research.maths.velocity_obstacles's time to collision), in
    one call."""
    ax, ay, rx, ry = _iapf_at_robot(px, py, qx, qy, centers, radii, groups, robot_radius, xi, eta, eq14, d_goal,
                                    length, cutoff)
    cx, cy = _proportional_command(ax + rx, ay + ry, max_speed, gain)
    ttc = _min_collision_time(cx, cy, px, py, robot_radius, centers, radii, velocities, margin)
    return ax, ay, rx, ry, cx, cy, ttc


def _arrays(obs: Observation, gains: GainsConfig):
    """The kernel's inputs: robot and goal coordinates, then the obstacle
    arrays checked by research.maths.velocity_obstacles's ``_obstacles`` and their groups,
    and the cut-off (inf for none)."""
    if gains.attraction not in ("eq13", "eq14"):
        raise ValueError(f"gains.attraction must be 'eq13' or 'eq14', got {gains.attraction!r}")
    c, r, u = _obstacles(obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities)
    groups = obs.obstacle_groups
    if groups is None or groups.shape[0] != c.shape[0]:
        groups = np.arange(c.shape[0])
    cutoff = math.inf if gains.repulsion_cutoff is None else float(gains.repulsion_cutoff)
    p, q = obs.position, obs.goal
    return (float(p[0]), float(p[1]), float(q[0]), float(q[1]), c, r, u, np.asarray(groups, dtype=np.int64)), cutoff


def field_and_collision(obs: Observation, gains: GainsConfig, margin: float) -> tuple[np.ndarray, Forces, float]:
    """``field_step`` and the time [s] to collision of its command (the
    horizon ignored, VO inflation ``margin`` [m]) in one compiled call: what
    IAPF-MVVO asks at every step."""
    if gains.velocity_mode != "proportional":
        from research.maths import velocity_obstacles as vo_compiled

        command, forces = field_step(obs, gains)
        ttc = vo_compiled.time_to_collision(command, obs.position, obs.radius, obs.obstacle_centers,
                                            obs.obstacle_radii, obs.obstacle_velocities, margin)
        return command, forces, ttc
    (px, py, qx, qy, c, r, u, g), cutoff = _arrays(obs, gains)
    ax, ay, rx, ry, cx, cy, ttc = _field_command_ttc(
        px, py, qx, qy, c, r, g, u, float(obs.radius), float(gains.xi), float(gains.eta), gains.attraction == "eq14",
        float(gains.d_goal), float(gains.repulsion_length), cutoff, float(obs.max_speed), float(gains.velocity_gain),
        float(margin),
    )
    forces = Forces(attractive=np.array([ax, ay]), repulsive=np.array([rx, ry]))
    return np.array([cx, cy]), forces, ttc


def field_step(obs: Observation, gains: GainsConfig) -> tuple[np.ndarray, Forces]:
    """``research.maths.potential_fields.field_step`` for the IAPF forces (eq. 8: the
    force at the robot and the velocity command it gives), compiled."""
    (px, py, qx, qy, c, r, _, g), cutoff = _arrays(obs, gains)
    ax, ay, rx, ry = _iapf_at_robot(
        px, py, qx, qy, c, r, g, float(obs.radius), float(gains.xi), float(gains.eta), gains.attraction == "eq14",
        float(gains.d_goal), float(gains.repulsion_length), cutoff,
    )
    forces = Forces(attractive=np.array([ax, ay]), repulsive=np.array([rx, ry]))
    return _command(ax + rx, ay + ry, obs.max_speed, gains), forces


def warm_up() -> None:
    """``research.maths.velocity_obstacles.warm_up`` and the compiled field, command and
    collision check once each (numba loads their machine code, or compiles
    it on a fresh checkout)."""
    from research.maths import velocity_obstacles as vo_compiled
    from research.bench.scenes import scene

    obs, _ = scene(10, moving=True, seed=0)
    vo_compiled.warm_up(obs)
    field_and_collision(obs, GainsConfig(), 0.0)
    field_step(obs, GainsConfig())
