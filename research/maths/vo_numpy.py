"""Velocity Obstacles for a holonomic disc robot among moving discs.

References
----------
P. Fiorini and Z. Shiller, "Motion planning in dynamic environments using
Velocity Obstacles", The International Journal of Robotics Research 17(7),
760-772, 1998.

"Motion Planning for Mobile Robots, Combining Artificial Potential Field and
Velocity Obstacle Algorithms" (IAPF-MVVO), section 2: the collision cone
(Eq. 1), the velocity obstacle (Eq. 2), the dangerous region (Eq. 3), the
reachable avoidance velocities (Eq. 4) and the To Goal (section 2.3.1 TG) and
Maximum Velocity (section 2.3.2 MV) strategies.

Conventions (units: metres, seconds, m/s)
-----------------------------------------
* The robot is a disc at ``p`` (2,) of radius ``r_R``. Obstacle ``i`` is a disc
  at ``c_i`` of radius ``r_i`` moving with constant velocity ``u_i``. Every
  obstacle is inflated to ``R_i = r_i + r_R + margin`` so the robot is a point
  (section 2).
* ``v`` (absolute robot velocity) is in ``VO_i`` iff some ``t`` in
  ``(0, horizon]`` has ``|(p - c_i) + t (v - u_i)| < R_i``. The inequality is
  strict: grazing an inflated disc is safe, so every ``VO_i`` is an open set and
  RAV (Eq. 4) is closed, which lets TG and MV attain their maxima exactly.
  ``horizon = inf`` is the paper's untruncated cone.
* A robot already inside (or touching) an inflated disc, ``|p - c_i| <= R_i``,
  would find every velocity in the strict definition above. Instead ``VO_i`` is
  then the open half-plane of velocities whose relative velocity ``v - u_i`` has
  a strictly positive component towards ``c_i`` (moving deeper), whatever the
  horizon; moving away or tangentially is allowed so the robot can get out.
  A robot centred exactly on ``c_i`` has no "deeper": that ``VO_i`` is empty.
* RV (reachable velocities) is the lens ``|v| <= max_speed`` and
  ``|v - v_current| <= max_accel * dt``. If ``|v_current|`` exceeds
  ``max_speed + max_accel * dt`` the lens is empty and the only answer is to
  decelerate as hard as allowed (the "stop" fallback).
* Membership tests on RV allow ``1e-12`` of the velocity scale for rounding.

Fallback chain of TG and MV (``VOChoice.fallback``)
----------------------------------------------------
``"none"``    the strategy's exact optimum.
``"widened"`` (MV only) the wedge held no RAV velocity; it is widened by
              ``widen_step`` until it does, at most to ``pi`` (the whole RV).
              The zero velocity belongs to every wedge, so this happens only
              when stopping is unsafe or unreachable, or when
              ``accept_stop=False`` refuses a stop as the wedge's answer.
``"max_ttc"`` RAV is empty (MV), or the goal ray holds no RAV velocity (TG):
              among RV samples and exact candidates, the velocity with the
              largest time to collision, ties broken by the speed towards the
              goal. The exact candidates include MV's optimum over the whole RV
              when one exists, so this is in RAV whenever RAV is not empty.
``"stop"``    RV is empty or nothing else is defined: the reachable velocity
              closest to zero (brake as hard as allowed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

# The brief's tie rule for MV: speeds closer than this are equal and the
# smaller angle to the goal wins.
SPEED_TIE_TOLERANCE = 1e-9  # [m/s]
# Angles to the goal closer than this are equal too; the velocity more to the
# left of the goal direction (larger ghat x v) then wins. Without it a scene
# symmetric about the goal line (a disc centred on it) is decided by the last
# ulp of arctan2, which differs between maths libraries (research.maths.velocity_obstacles).
ANGLE_TIE_TOLERANCE = 1e-9  # [rad]
# Exact vertices lie on set boundaries where rounding decides membership; MV
# and TG test copies moved this far (times the velocity scale) into each
# neighbouring sector. About 1e6 ulps: beyond rounding, below any speed that
# matters.
_NUDGE = 1e-10  # [-]
# Points on a wedge edge have to count as in the wedge despite rounding.
_WEDGE_TOLERANCE = 1e-12  # [rad]
# Rounding allowance of RV membership, times the velocity scale.
_RV_TOLERANCE = 1e-12  # [-]
# Candidates x cones evaluated per block: bounds memory at N = 1000 obstacles.
_BLOCK = 1 << 18
# Two unit directions whose cross product is below this are parallel.
_PARALLEL = 1e-12  # [-]
# Below this many static cones the binary-search prefilter does not pay.
_FAN_MIN = 16
# A direction counts as inside a static arc only this far from its ends: far
# above the rounding of atan2 / asin, below the angle a nudge moves (about
# 1e-10 rad at full speed), so nudged copies are still sorted by the arcs.
_FAN_MARGIN = 1e-12  # [rad]
# Nearly touching obstacles have half-angles near pi/2, where asin amplifies
# rounding beyond the margin: they stay with the exact kernel only.
_FAN_MAX_HALF_ANGLE = 1.5  # [rad]
# The covering prefilter pays only with many cones; it holds at most this many.
_COVER_MIN, _COVER_SIZE = 48, 12
# Above this many curve pairs the pairwise vertices are formed only for the
# pairs that meet in a cell of a quadtree over RV not covered by one cone;
# cells are split until they hold at most _LEAF_PAIRS pairs or reach
# _GRID_DEPTH levels. Below the threshold the quadtree costs more than it saves.
_GRID_MIN_PAIRS = 2000
_LEAF_PAIRS = 28
_GRID_DEPTH = 10


# --------------------------------------------------------------------------
# Data
# --------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Cones:
    """The velocity obstacles VO_i of N obstacles seen from one robot position
    (Eq. 1-2). Arrays are read-only.

    apex: (N, 2) [m/s] u_i, the translation of the collision cone (Eq. 2).
    axis: (N, 2) [-] unit vector from p to c_i; (1, 0) when c_i == p.
    half_angle: (N,) [rad] asin(R_i / |c_i - p|); pi/2 when |c_i - p| <= R_i,
        where VO_i is the open half-plane {v : (v - u_i) . axis_i > 0}.
    distance: (N,) [m] |c_i - p|.
    radius: (N,) [m] R_i = r_i + r_R + margin.
    relative_position: (N, 2) [m] c_i - p.
    horizon: [s] truncation time of every cone; inf for the paper's cones.
    """

    apex: np.ndarray
    axis: np.ndarray
    half_angle: np.ndarray
    distance: np.ndarray
    radius: np.ndarray
    relative_position: np.ndarray
    horizon: float

    @property
    def n(self) -> int:
        """Number of obstacles N."""
        return int(self.radius.shape[0])

    @property
    def inside(self) -> np.ndarray:
        """(N,) bool: the robot is inside or touching inflated disc i."""
        return self.distance <= self.radius

    @property
    def truncated(self) -> np.ndarray:
        """(N,) bool: cone i is cut by the horizon (finite horizon, robot outside)."""
        return np.isfinite(self.horizon) & ~self.inside

    def edge_directions(self) -> np.ndarray:
        """(N, 2, 2) [-] unit directions of the two cone edges: [:, 0] is the
        axis turned by +half_angle (counter-clockwise), [:, 1] by -half_angle.
        For a robot inside, the two edges are the two halves of the boundary
        line of the half-plane."""
        return np.stack(
            [_rotate(self.axis, self.half_angle), _rotate(self.axis, -self.half_angle)], axis=1
        )

    def edge_offsets(self) -> np.ndarray:
        """(N,) [m/s] distance from the apex along each edge where the VO
        boundary starts: sqrt(d^2 - R^2) / horizon for a truncated cone (the
        edge touches the truncation circle there), 0 otherwise."""
        gap = np.maximum((self.distance - self.radius) * (self.distance + self.radius), 0.0)
        return np.where(self.truncated, np.sqrt(gap) / self.horizon, 0.0)

    def edges(self, length: float = 1.0) -> np.ndarray:
        """Cone edges as segments for drawing: (N, 2, 2, 2) [m/s], indexed
        [obstacle, edge (+half_angle, -half_angle), (start, end), xy]. Each
        segment starts where the VO boundary leaves the truncation circle (the
        apex for untruncated cones) and is ``length`` [m/s] long."""
        directions = self.edge_directions()
        start = self.apex[:, None, :] + self.edge_offsets()[:, None, None] * directions
        return np.stack([start, start + length * directions], axis=2)

    def truncation_circles(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres (N, 2) [m/s] and radii (N,) [m/s] of the circles that close
        truncated cones: u_i + (c_i - p) / horizon and R_i / horizon (velocities
        reaching the inflated disc exactly at t = horizon). Radius 0, centre at
        the apex, where the cone is not truncated."""
        trunc = self.truncated
        h = self.horizon if np.isfinite(self.horizon) else 1.0
        centres = np.where(trunc[:, None], self.apex + self.relative_position / h, self.apex)
        return centres, np.where(trunc, self.radius / h, 0.0)


@dataclass(frozen=True, eq=False)
class VOChoice:
    """The velocity chosen by TG (section 2.3.1) or MV (section 2.3.2).

    velocity: (2,) [m/s]; strategy: "tg" or "mv"; fallback: "none", "widened",
    "max_ttc" or "stop" (see the module docstring); half_angle_used [rad]: the
    half-angle of the wedge around the goal direction the velocity was chosen
    from (0 for TG's ray, pi for the whole RV); speed: |velocity| [m/s].
    """

    velocity: np.ndarray
    strategy: str
    fallback: str
    half_angle_used: float
    speed: float


class _ConeData(NamedTuple):
    """Flat per-obstacle arrays for the membership kernels, (N,) each."""

    x0x: np.ndarray  # [m] p - c_i
    x0y: np.ndarray
    ux: np.ndarray  # [m/s] u_i
    uy: np.ndarray
    radius: np.ndarray  # [m] R_i
    gap: np.ndarray  # [m^2] |p - c_i|^2 - R_i^2, <= 0 inside
    horizon: float  # [s]


class _RV(NamedTuple):
    """Reachable velocities: |v| <= vmax and |v - vc| <= reach."""

    vmax: float  # [m/s]
    vc: np.ndarray  # (2,) [m/s]
    reach: float  # [m/s] max_accel * dt
    tol: float  # [m/s] rounding allowance of membership
    scale: float  # [m/s] velocity scale of the problem


class _Curves(NamedTuple):
    """Boundary curves of the MV region, lines and circles."""

    line_point: np.ndarray  # (L, 2) [m/s]
    line_dir: np.ndarray  # (L, 2) unit
    line_lo: np.ndarray  # (L,) [m/s] the line is the ray lambda >= line_lo
    circle_centre: np.ndarray  # (C, 2) [m/s]
    circle_radius: np.ndarray  # (C,) [m/s]


# --------------------------------------------------------------------------
# Small vector helpers
# --------------------------------------------------------------------------


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _norm(a: np.ndarray) -> np.ndarray:
    # Not np.hypot: several times slower, and velocities here are far from overflow.
    x, y = a[..., 0], a[..., 1]
    return np.sqrt(x * x + y * y)


def _perp(a: np.ndarray) -> np.ndarray:
    return np.stack([-a[..., 1], a[..., 0]], axis=-1)


def _rotate(a: np.ndarray, angle: np.ndarray | float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * a[..., 0] - s * a[..., 1], s * a[..., 0] + c * a[..., 1]], axis=-1)


def _unit(a: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    n = _norm(a)[..., None]
    fb = np.zeros_like(a) if fallback is None else np.broadcast_to(fallback, a.shape)
    return np.where(n > 0.0, a / np.where(n > 0.0, n, 1.0), fb)


def _angle_to(points: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(K,) [rad] in [0, pi] between each point and the unit ``direction``;
    0 for the zero vector, which belongs to every wedge."""
    # + 0.0 turns the -0.0 dot product of the zero vector into +0.0, whose
    # angle is 0 (atan2(0, -0.0) is pi).
    return np.arctan2(np.abs(_cross(direction, points)), _dot(points, direction) + 0.0)


# --------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------


def _vector(x: np.ndarray, name: str) -> np.ndarray:
    a = np.array(x, dtype=float)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 2-vector, got {x!r}")
    return a


def _points(x: np.ndarray, name: str) -> np.ndarray:
    a = np.array(x, dtype=float)
    if a.size == 0:
        return a.reshape(0, 2)
    a = np.atleast_2d(a)
    if a.ndim != 2 or a.shape[1] != 2 or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite (K, 2) array, got shape {a.shape}")
    return a


def _nonnegative(x: float, name: str) -> float:
    v = float(x)
    if not np.isfinite(v) or v < 0.0:
        raise ValueError(f"{name} must be finite and >= 0, got {x!r}")
    return v


def _make_rv(v_current: np.ndarray, max_speed: float, max_accel: float, dt: float) -> _RV:
    vc = _vector(v_current, "v_current")
    vmax = _nonnegative(max_speed, "max_speed")
    reach = _nonnegative(max_accel, "max_accel") * _nonnegative(dt, "dt")
    scale = max(vmax, float(np.hypot(vc[0], vc[1])), reach)
    scale = scale if scale > 0.0 else 1e-12
    return _RV(vmax, vc, reach, _RV_TOLERANCE * scale, scale)


def _in_rv(points: np.ndarray, rv: _RV, slack: float = 0.0) -> np.ndarray:
    tol = rv.tol + slack
    return (_norm(points) <= rv.vmax + tol) & (_norm(points - rv.vc) <= rv.reach + tol)


def _stop_velocity(rv: _RV) -> np.ndarray:
    """The velocity reachable in one step closest to zero (2,) [m/s]."""
    speed = float(np.hypot(rv.vc[0], rv.vc[1]))
    if speed <= rv.reach:
        return np.zeros(2)
    return rv.vc * ((speed - rv.reach) / speed)


def _rv_is_empty(rv: _RV) -> bool:
    return bool(_norm(_stop_velocity(rv)) > rv.vmax + rv.tol)


def _goal_direction(position: np.ndarray, goal: np.ndarray, v_current: np.ndarray) -> np.ndarray:
    """Unit vector from the robot to the goal (2,). At the goal the direction
    is undefined: the current velocity's direction is used, or +x at rest."""
    for d in (goal - position, v_current):
        n = float(np.hypot(d[0], d[1]))
        if n > 0.0 and np.isfinite(n):
            return d / n
    return np.array([1.0, 0.0])


# --------------------------------------------------------------------------
# Eq. 1-3: cones and membership
# --------------------------------------------------------------------------


def velocity_obstacles(
    position: np.ndarray,
    robot_radius: float,
    centers: np.ndarray,
    radii: np.ndarray,
    velocities: np.ndarray,
    *,
    horizon: float = np.inf,
    margin: float = 0.0,
) -> Cones:
    """The velocity obstacle of every obstacle (Eq. 1-2).

    Eq. 1 is the collision cone of relative velocities whose ray hits the
    inflated disc; Eq. 2 translates it by the obstacle velocity u_i.

    position: (2,) [m] robot centre p. robot_radius: [m] r_R >= 0.
    centers: (N, 2) [m] c_i. radii: (N,) [m] r_i >= 0. velocities: (N, 2) [m/s] u_i.
    horizon: [s] > 0, truncation time (inf: untruncated cones).
    margin: [m] >= 0 added to every inflated radius.
    """
    p = _vector(position, "position")
    c = _points(centers, "centers")
    u = _points(velocities, "velocities")
    r = np.array(radii, dtype=float).reshape(-1)
    if u.shape != c.shape or r.shape != (c.shape[0],):
        raise ValueError(f"centers {c.shape}, radii {r.shape}, velocities {u.shape} disagree")
    if not np.all(np.isfinite(r)) or np.any(r < 0.0):
        raise ValueError("radii must be finite and >= 0")
    h = float(horizon)
    if np.isnan(h) or h <= 0.0:
        raise ValueError(f"horizon must be > 0, got {horizon!r}")
    inflated = r + _nonnegative(robot_radius, "robot_radius") + _nonnegative(margin, "margin")
    rel = c - p
    # hypot: neither overflow for far obstacles nor underflow for a centre a
    # hair from p, whose axis must still point at it.
    d = np.hypot(rel[:, 0], rel[:, 1])
    axis = np.where(d[:, None] > 0.0, rel / np.where(d > 0.0, d, 1.0)[:, None], np.array([1.0, 0.0]))
    with np.errstate(over="ignore"):  # d subnormal: the ratio saturates at 1 anyway
        ratio = np.minimum(np.maximum(inflated / np.where(d > 0.0, d, 1.0), 0.0), 1.0)
    half = np.where(d > inflated, np.arcsin(ratio), np.pi / 2)
    arrays = [u, axis, half, d, inflated, rel]
    for a in arrays:
        a.setflags(write=False)
    return Cones(*arrays, horizon=h)


def _cone_data(cones: Cones, keep: np.ndarray | None = None) -> _ConeData:
    sel = slice(None) if keep is None else keep
    x0 = -cones.relative_position[sel]
    d, rad = cones.distance[sel], cones.radius[sel]
    return _ConeData(
        x0[:, 0], x0[:, 1], cones.apex[sel, 0], cones.apex[sel, 1], rad, (d - rad) * (d + rad), cones.horizon
    )


def _collision_time_kernel(
    wx: np.ndarray, wy: np.ndarray, x0x: np.ndarray, x0y: np.ndarray, radius: np.ndarray, gap: np.ndarray
) -> np.ndarray:
    """Earliest t >= 0 with |x0 + t w| < R, broadcast over all arguments [s].

    Roots of |x0 + t w|^2 = R^2, i.e. a t^2 + 2 b t + gap = 0 with a = |w|^2,
    b = x0 . w. The discriminant is written a R^2 - (x0 x w)^2 (Lagrange's
    identity) because b^2 - a gap cancels catastrophically for far obstacles,
    and the entry root as gap / (sqrt(disc) - b), which does not cancel when
    b < 0.
    """
    a = wx * wx + wy * wy
    b = x0x * wx + x0y * wy
    cr = x0x * wy - x0y * wx
    return entry_times(a, b, cr, gap, radius)


def entry_times(a, b, cross, gap, radius) -> np.ndarray:
    """Earliest t >= 0 with |x0 + t w| < R from a = |w|^2, b = x0 . w,
    cross = x0 x w and gap = |x0|^2 - R^2 (broadcast) [s]: the entry root of
    ``_collision_time_kernel`` in its non-cancelling forms; 0 when already
    inside and moving deeper, inf when never (grazing does not count). Shared
    with research.planners.baselines.dwa's rollouts."""
    disc = a * (radius * radius) - cross * cross
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        entry = gap / (np.sqrt(np.maximum(disc, 0.0)) - b)
    entry = np.where(disc > 0.0, entry, np.inf)
    return np.where(b < 0.0, np.where(gap <= 0.0, 0.0, entry), np.inf)


def _hit_kernel(
    wx: np.ndarray,
    wy: np.ndarray,
    x0x: np.ndarray,
    x0y: np.ndarray,
    radius: np.ndarray,
    gap: np.ndarray,
    horizon: float,
) -> np.ndarray:
    """v in VO_i (Eq. 1-2) as "collision time < horizon", broadcast (bool)."""
    if np.isinf(horizon):
        # Same predicate as the finite branch with the division skipped: every
        # finite collision time is below an infinite horizon.
        b = x0x * wx + x0y * wy
        cr = x0x * wy - x0y * wx
        disc = (wx * wx + wy * wy) * (radius * radius) - cr * cr
        return (b < 0.0) & ((gap <= 0.0) | (disc > 0.0))
    return _collision_time_kernel(wx, wy, x0x, x0y, radius, gap) < horizon


def _block_rows(n_cones: int) -> int:
    return max(1, _BLOCK // max(n_cones, 1))


def _any_hit(points: np.ndarray, cd: _ConeData) -> np.ndarray:
    """(K,) bool: point k in some VO_i of ``cd`` (Eq. 3)."""
    k, n = points.shape[0], cd.radius.shape[0]
    out = np.zeros(k, dtype=bool)
    if n == 0 or k == 0:
        return out
    step = _block_rows(n)
    for i in range(0, k, step):  # blocks of candidates, bounded memory; vectorised over cones
        blk = points[i : i + step]
        wx, wy = blk[:, :1] - cd.ux, blk[:, 1:] - cd.uy
        out[i : i + step] = _hit_kernel(wx, wy, cd.x0x, cd.x0y, cd.radius, cd.gap, cd.horizon).any(axis=1)
    return out


def _min_collision_time(points: np.ndarray, cd: _ConeData) -> np.ndarray:
    k, n = points.shape[0], cd.radius.shape[0]
    out = np.full(k, np.inf)
    if n == 0 or k == 0:
        return out
    step = _block_rows(n)
    for i in range(0, k, step):
        blk = points[i : i + step]
        wx, wy = blk[:, :1] - cd.ux, blk[:, 1:] - cd.uy
        out[i : i + step] = _collision_time_kernel(wx, wy, cd.x0x, cd.x0y, cd.radius, cd.gap).min(axis=1)
    return out


def in_velocity_obstacles(v: np.ndarray, cones: Cones) -> np.ndarray:
    """Exact membership of velocities in each velocity obstacle (Eq. 1-2).

    v: (K, 2) [m/s] absolute robot velocities (a single (2,) is read as K = 1).
    Returns (K, N) bool, True iff v_k is in VO_i: the relative motion enters the
    open inflated disc i at some t in (0, horizon] (closed-form roots of
    |x0 + t w|^2 = R^2), or, with the robot already inside, moves deeper.
    """
    pts = _points(v, "v")
    cd = _cone_data(cones)
    wx, wy = pts[:, :1] - cd.ux, pts[:, 1:] - cd.uy
    return _hit_kernel(wx, wy, cd.x0x, cd.x0y, cd.radius, cd.gap, cd.horizon)


def in_union(v: np.ndarray, cones: Cones) -> np.ndarray:
    """v in the dangerous region, the union of all VO_i (Eq. 3).

    v: (K, 2) [m/s]. Returns (K,) bool; all False without obstacles.
    """
    return _any_hit(_points(v, "v"), _cone_data(cones))


def time_to_collision(v: np.ndarray, cones: Cones) -> np.ndarray:
    """Earliest time [s] of entering any inflated disc under constant relative
    velocity, ignoring the horizon.

    v: (K, 2) [m/s]. Returns (K,): 0 if already inside a disc and moving deeper,
    inf if no disc is ever entered (grazing does not count).
    """
    return _min_collision_time(_points(v, "v"), _cone_data(cones))


# --------------------------------------------------------------------------
# Eq. 4: reachable velocities
# --------------------------------------------------------------------------


def _exit_distance(start: np.ndarray, directions: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """(H,) distance along each unit direction from ``start`` (inside the
    disc) to the circle; 0 where rounding puts ``start`` outside."""
    rel = start - centre
    beta = _dot(directions, rel)
    disc = radius * radius - _cross(directions, rel) ** 2
    return np.maximum(np.sqrt(np.maximum(disc, 0.0)) - beta, 0.0)


def reachable_velocity_samples(
    v_current: np.ndarray,
    max_speed: float,
    max_accel: float,
    dt: float,
    *,
    n_headings: int = 72,
    n_speeds: int = 8,
) -> np.ndarray:
    """A polar grid of velocities covering RV (Eq. 4), for drawing and for the
    max-time-to-collision fallback.

    RV is convex, so it is star-shaped from any of its points. The grid is
    centred on q0 = v_current (or, if v_current is faster than max_speed, on
    the RV point closest to zero): ``n_headings`` equally spaced headings, and
    on each ``n_speeds`` equally spaced points from q0 out to the RV boundary
    in that heading (the last one on the boundary). q0, v_current and the zero
    velocity are added when they are in RV. If RV is empty the single sample is
    the velocity reachable in one step closest to zero.

    v_current: (2,) [m/s]; max_speed [m/s]; max_accel [m/s^2]; dt [s].
    Returns (K, 2) [m/s], K <= n_headings * n_speeds + 3.
    """
    rv = _make_rv(v_current, max_speed, max_accel, dt)
    if n_headings < 1 or n_speeds < 1:
        raise ValueError("n_headings and n_speeds must be >= 1")
    stop = _stop_velocity(rv)
    if _rv_is_empty(rv):
        return stop[None, :]
    q0 = rv.vc if _norm(rv.vc) <= rv.vmax else stop
    theta = 2.0 * np.pi * np.arange(n_headings) / n_headings
    directions = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    reach = np.minimum(
        _exit_distance(q0, directions, np.zeros(2), rv.vmax), _exit_distance(q0, directions, rv.vc, rv.reach)
    )
    # Pull the outermost ring off the boundary by more than its rounding error.
    reach = np.maximum(reach - rv.tol, 0.0)
    fractions = np.arange(1, n_speeds + 1) / n_speeds
    grid = q0 + (reach[:, None, None] * fractions[None, :, None]) * directions[:, None, :]
    extras = np.stack([q0, rv.vc, np.zeros(2)])
    samples = np.concatenate([extras[:1], grid.reshape(-1, 2), extras[1:]])
    keep = _in_rv(samples, rv)
    keep[0] = True  # q0 is in RV by construction; never return an empty grid
    return samples[keep]


def rav_samples(samples: np.ndarray, cones: Cones) -> np.ndarray:
    """The samples outside the dangerous region: RAV = RV minus Eq. 3 (Eq. 4).

    samples: (K, 2) [m/s], normally from ``reachable_velocity_samples``.
    Returns (K', 2) [m/s], K' <= K, in the input order.
    """
    pts = _points(samples, "samples")
    if pts.shape[0] == 0 or cones.n == 0:
        return pts
    # Only the cones that can meet a disc around the samples can hold one
    # (the test is conservative): far obstacles cost one vectorised pass.
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    keep = _cone_meets_disc(cones, centre, float(_norm(pts - centre).max()), use_horizon=True)
    cd = _cone_data(cones, keep)
    # Cones in growing blocks, each tested only on the samples still free: in
    # a crowd the first cones already hit most samples.
    free = np.ones(pts.shape[0], dtype=bool)
    start, block, n = 0, 32, cd.radius.shape[0]
    while start < n:
        idx = np.flatnonzero(free)
        if idx.shape[0] == 0:
            break
        part = _ConeData(*(a[start : start + block] for a in cd[:-1]), cd.horizon)
        free[idx] = ~_any_hit(pts[idx], part)
        start, block = start + block, 2 * block
    return pts[free]


# --------------------------------------------------------------------------
# Pruning and exact boundary geometry
# --------------------------------------------------------------------------


def _cone_meets_disc(cones: Cones, centre: np.ndarray, radius: float, *, use_horizon: bool) -> np.ndarray:
    """(N,) bool, conservative: False only if VO_i misses the disc.

    The untruncated cone is tested by the distance from the disc centre to the
    cone; a truncated cone also lies outside |w| < (d - R) / horizon (no
    relative velocity slower than that reaches the disc in time).
    """
    z = centre - cones.apex
    zn = _norm(z)
    cos_phi = _dot(z, cones.axis) / np.where(zn > 0.0, zn, 1.0)
    gap = np.arccos(np.minimum(np.maximum(cos_phi, -1.0), 1.0)) - cones.half_angle
    dist = np.where(gap <= 0.0, 0.0, np.where(gap >= np.pi / 2, zn, zn * np.sin(np.minimum(gap, np.pi / 2))))
    slack = 1e-9 * (radius + zn) + 1e-12
    meets = (dist <= radius + slack) & (cones.radius > 0.0) & (cones.distance > 0.0)
    if use_horizon and np.isfinite(cones.horizon):
        near = (cones.distance - cones.radius) / cones.horizon
        meets &= ~(cones.truncated & (zn + radius + slack < near))
    return meets


def _disc_inside_some_cone(cones: Cones, centre: np.ndarray, radius: float, margin: float) -> bool:
    """True if one VO_i certainly contains the whole disc, then RAV is empty.

    Inside an untruncated cone the distance of w = centre - u_i to the
    boundary is |w| sin(half_angle - angle to the axis), which is
    (R (-b) - sqrt(d^2 - R^2) |x0 x w|) / d^2 with b = x0 . w; inside a
    half-plane (robot inside the disc) it is -b / d. Truncated cones are not
    tested (this is only a shortcut)."""
    x0 = -cones.relative_position
    w = centre - cones.apex
    b = _dot(x0, w)
    cr = np.abs(_cross(x0, w))
    d, rad = cones.distance, cones.radius
    gap = np.maximum((d - rad) * (d + rad), 0.0)
    d2 = d * d
    depth_cone = (rad * -b - np.sqrt(gap) * cr) / np.where(d2 > 0.0, d2, 1.0)
    depth_half = -b / np.where(d > 0.0, d, 1.0)
    depth = np.where(cones.inside, depth_half, depth_cone)
    ok = (d2 > 0.0) & (rad > 0.0) & ~cones.truncated & (b < 0.0)
    return bool(np.any(ok & (depth >= radius + margin)))


def _rv_bounding_disc(rv: _RV) -> tuple[np.ndarray, float]:
    if rv.reach <= rv.vmax:
        return rv.vc, rv.reach
    return np.zeros(2), rv.vmax


def _boundary_curves(cones: Cones) -> _Curves:
    """Cone edges (2 rays per cone) and truncation circles of ``cones``."""
    directions = cones.edge_directions().reshape(-1, 2)
    apex = np.repeat(cones.apex, 2, axis=0)
    offsets = np.repeat(cones.edge_offsets(), 2)
    centres, radii = cones.truncation_circles()
    trunc = cones.truncated
    return _Curves(apex, directions, offsets, centres[trunc], radii[trunc])


def _line_line(
    p1: np.ndarray, d1: np.ndarray, lo1: np.ndarray, p2: np.ndarray, d2: np.ndarray, lo2: np.ndarray, tol: float
) -> tuple[np.ndarray, ...]:
    """Intersections of paired rays p + lambda d, lambda >= lo.

    Returns points (M, 2), the two unit normals (M, 2) each, and the first
    ray's direction (M, 2)."""
    if p1.shape[0] == 0:
        return (np.zeros((0, 2)),) * 4
    den = _cross(d1, d2)
    ok = np.abs(den) > _PARALLEL
    den = np.where(ok, den, 1.0)
    rel = p2 - p1
    lam = _cross(rel, d2) / den
    mu = _cross(rel, d1) / den
    ok &= (lam >= lo1 - tol) & (mu >= lo2 - tol)
    pts = p1[ok] + lam[ok, None] * d1[ok]
    return pts, _perp(d1[ok]), _perp(d2[ok]), d1[ok]


def _line_circle(
    p: np.ndarray, d: np.ndarray, lo: np.ndarray, centre: np.ndarray, radius: np.ndarray, tol: float
) -> tuple[np.ndarray, ...]:
    """Intersections of paired rays and circles; near-tangent pairs give the
    tangent point. Returns points, line normals, circle normals, line directions."""
    if p.shape[0] == 0:
        return (np.zeros((0, 2)),) * 4
    rel = p - centre
    beta = _dot(d, rel)
    cr = _cross(d, rel)
    ok = np.abs(cr) <= radius + tol
    root = np.sqrt(np.maximum(radius * radius - cr * cr, 0.0))
    out: list[tuple[np.ndarray, ...]] = []
    for sign in (1.0, -1.0):
        lam = sign * root - beta
        sel = ok & (lam >= lo - tol)
        pts = p[sel] + lam[sel, None] * d[sel]
        n_line = _perp(d[sel])
        n_circle = _unit(pts - centre[sel], n_line)
        out.append((pts, n_line, n_circle, d[sel]))
    return tuple(np.concatenate(parts) for parts in zip(*out))


def _circle_circle(
    c1: np.ndarray, r1: np.ndarray, c2: np.ndarray, r2: np.ndarray, tol: float
) -> tuple[np.ndarray, ...]:
    """Intersections of paired circles. Returns points and the two normals."""
    if c1.shape[0] == 0:
        return (np.zeros((0, 2)),) * 3
    rel = c2 - c1
    d = _norm(rel)
    ok = (d > 0.0) & (d <= r1 + r2 + tol) & (d >= np.abs(r1 - r2) - tol)
    c1, r1, c2, r2, rel, d = c1[ok], r1[ok], c2[ok], r2[ok], rel[ok], d[ok]
    ex = rel / d[:, None]
    along = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d)
    across = np.sqrt(np.maximum(r1 * r1 - along * along, 0.0))
    foot, side = c1 + along[:, None] * ex, across[:, None] * _perp(ex)
    pts = np.concatenate([foot + side, foot - side])
    c1, c2 = np.concatenate([c1, c1]), np.concatenate([c2, c2])
    n1 = _unit(pts - c1, np.concatenate([ex, ex]))
    n2 = _unit(pts - c2, -np.concatenate([ex, ex]))
    return pts, n1, n2


def _nudged(
    points: np.ndarray, n1: np.ndarray, n2: np.ndarray, delta: float, along: np.ndarray | None = None
) -> np.ndarray:
    """Each vertex and one copy moved by ``delta`` into each of the four
    sectors its two curves make (directions +-n1 +-n2); for a vertex on a
    wedge edge also two copies along that edge, so a wedge of half-angle 0 (a
    single ray) keeps candidates."""
    if points.shape[0] == 0:
        return points
    out = [points]
    for s1 in (1.0, -1.0):
        for s2 in (1.0, -1.0):
            out.append(points + delta * _unit(s1 * n1 + s2 * n2))
    if along is not None:
        out += [points + delta * along, points - delta * along]
    return np.concatenate(out)


def _arc_extremes(centres: np.ndarray, radii: np.ndarray, ghat: np.ndarray, delta: float) -> np.ndarray:
    """The farthest point from the origin of each circle, with copies nudged
    along its normal. A circle centred at the origin has every point farthest;
    the goal direction is taken, the best one under the angle tie-break."""
    outward = _unit(centres, ghat)
    pts = centres + radii[:, None] * outward
    return np.concatenate([pts, pts - delta * outward, pts + delta * outward])


def _line_ranges_in_rv(curves: _Curves, rv: _RV, slack: float) -> tuple[np.ndarray, np.ndarray]:
    """For each cone ray: does its part inside RV exist, and the largest |v| on
    that part (|v| is convex along a line, so an end point). (L,) bool, (L,) [m/s]."""
    p, d, lo = curves.line_point, curves.line_dir, curves.line_lo
    lo_all, hi_all = lo.copy(), np.full(lo.shape, np.inf)
    for centre, radius in ((np.zeros(2), rv.vmax), (rv.vc, rv.reach)):
        rel = p - centre
        beta = _dot(d, rel)
        disc = (radius + slack) ** 2 - _cross(d, rel) ** 2
        root = np.sqrt(np.maximum(disc, 0.0))
        lo_all = np.where(disc >= 0.0, np.maximum(lo_all, -beta - root), np.inf)
        hi_all = np.where(disc >= 0.0, np.minimum(hi_all, root - beta), -np.inf)
    meets = lo_all <= hi_all
    lo_f = np.where(meets, lo_all, 0.0)
    hi_f = np.where(meets, hi_all, 0.0)
    ub = np.maximum(_norm(p + lo_f[:, None] * d), _norm(p + hi_f[:, None] * d))
    return meets, np.where(meets, ub, -np.inf)


def _circles_in_rv(curves: _Curves, rv: _RV, slack: float) -> tuple[np.ndarray, np.ndarray]:
    """Conservative: can each truncation circle meet RV, and an upper bound of
    |v| on it. (C,) bool, (C,) [m/s]."""
    m, rho = curves.circle_centre, curves.circle_radius
    meets = np.ones(rho.shape, dtype=bool)
    for centre, radius in ((np.zeros(2), rv.vmax), (rv.vc, rv.reach)):
        dist = _norm(m - centre)
        meets &= (dist <= rho + radius + slack) & (dist >= rho - radius - slack)
    ub = np.minimum(_norm(m) + rho, rv.vmax + rv.tol)
    return meets, np.where(meets, ub, -np.inf)


class _Fan(NamedTuple):
    """Untruncated cones with their apex at the origin (static obstacles):
    their union is a set of open arcs of directions, merged and sorted, so a
    direction is tested by binary search instead of against every cone."""

    start: np.ndarray  # (J,) [rad] in [-pi, pi]
    end: np.ndarray  # (J,) [rad]


class _Scene(NamedTuple):
    """Everything MV needs that does not depend on the wedge half-angle."""

    ghat: np.ndarray  # (2,) unit goal direction
    rv: _RV
    delta: float  # [m/s] nudge distance
    cd: _ConeData  # cones that can meet RV, for membership
    fan: _Fan | None  # prefilter for cd, None if few cones qualify
    cover: _ConeData | None  # the cones covering most of RV, tested first
    cd_ttc: _ConeData  # cones whose untruncated cone meets RV, for collision times
    curves: _Curves
    base_centre: np.ndarray  # (2, 2) the RV circles: speed limit, reach
    base_radius: np.ndarray  # (2,)
    line_meets: np.ndarray
    line_ub: np.ndarray
    circle_meets: np.ndarray
    circle_ub: np.ndarray
    fixed: np.ndarray  # (F, 2) nudged candidates independent of the wedge
    lens: np.ndarray  # (E, 2) nudged RV-only candidates, for the fallback


def _static_fan(cones: Cones) -> _Fan | None:
    sel = np.all(cones.apex == 0.0, axis=1) & ~cones.truncated & (cones.distance > 0.0) & (cones.radius > 0.0)
    sel &= cones.half_angle <= _FAN_MAX_HALF_ANGLE
    if np.count_nonzero(sel) < _FAN_MIN:
        return None
    phi = np.arctan2(cones.axis[sel, 1], cones.axis[sel, 0])
    lo, hi = phi - cones.half_angle[sel], phi + cones.half_angle[sel]
    wrap = 2.0 * np.pi * np.floor((lo + np.pi) / (2.0 * np.pi))
    lo, hi = lo - wrap, hi - wrap
    over = hi > np.pi
    lo = np.concatenate([lo, np.full(np.count_nonzero(over), -np.pi)])
    hi = np.concatenate([np.minimum(hi, np.pi), hi[over] - 2.0 * np.pi])
    order = np.argsort(lo, kind="stable")
    lo, hi = lo[order], hi[order]
    reach = np.maximum.accumulate(hi)
    # Only overlapping arcs merge: the point where two open arcs touch is free.
    first = np.flatnonzero(np.concatenate([[True], lo[1:] >= reach[:-1]]))
    return _Fan(lo[first], np.maximum.reduceat(hi, first))


def _fan_hits(points: np.ndarray, fan: _Fan) -> np.ndarray:
    """(K,) bool: certainly inside a static cone (a prefilter: False may still hit)."""
    theta = np.arctan2(points[:, 1], points[:, 0])
    idx = np.searchsorted(fan.start, theta, side="right") - 1
    safe = np.maximum(idx, 0)
    return (
        (idx >= 0)
        & (theta > fan.start[safe] + _FAN_MARGIN)
        & (theta < fan.end[safe] - _FAN_MARGIN)
        & (_norm(points) > 0.0)
    )


def _free(points: np.ndarray, scene: _Scene) -> np.ndarray:
    """(K,) bool: outside the union (Eq. 3), decided by the exact kernel of
    in_union. The static-arc prefilter only skips points certainly inside;
    the covering cones go first because in a crowded scene they reject most
    candidates after a few cones instead of all of them."""
    free = np.ones(points.shape[0], dtype=bool)
    if scene.fan is not None:
        free &= ~_fan_hits(points, scene.fan)
    if scene.cover is not None:
        idx = np.flatnonzero(free)
        free[idx] = ~_any_hit(points[idx], scene.cover)
    idx = np.flatnonzero(free)
    free[idx] = ~_any_hit(points[idx], scene.cd)
    return free


def _covering_cones(cd: _ConeData, rv: _RV) -> _ConeData | None:
    """Greedy set cover of coarse RV samples by the cones of ``cd``."""
    n = cd.radius.shape[0]
    if n < _COVER_MIN:
        return None
    samples = reachable_velocity_samples(rv.vc, rv.vmax, rv.reach, 1.0, n_headings=24, n_speeds=4)
    hits = _hit_kernel(
        samples[:, :1] - cd.ux, samples[:, 1:] - cd.uy, cd.x0x, cd.x0y, cd.radius, cd.gap, cd.horizon
    )
    chosen: list[int] = []
    uncovered = np.ones(samples.shape[0], dtype=bool)
    for _ in range(_COVER_SIZE):  # a dozen greedy picks, each vectorised over cones
        gain = hits[uncovered].sum(axis=0)
        best = int(np.argmax(gain))
        if gain[best] == 0:
            break
        chosen.append(best)
        uncovered &= ~hits[:, best]
    if not chosen:
        return None
    return _ConeData(*(a[chosen] for a in cd[:-1]), cd.horizon)


def _build_scene(ghat: np.ndarray, rv: _RV, cones: Cones) -> _Scene:
    centre, radius = _rv_bounding_disc(rv)
    keep = _cone_meets_disc(cones, centre, radius, use_horizon=True)
    keep_ttc = _cone_meets_disc(cones, centre, radius, use_horizon=False)
    sub = Cones(
        cones.apex[keep], cones.axis[keep], cones.half_angle[keep], cones.distance[keep],
        cones.radius[keep], cones.relative_position[keep], cones.horizon,
    )
    curves = _boundary_curves(sub)
    delta = _NUDGE * rv.scale
    tol = 10.0 * delta
    base_centre = np.stack([np.zeros(2), rv.vc])
    base_radius = np.array([rv.vmax, rv.reach])

    # RV lens: its two corners, the extremes of its arcs, and special points.
    pts, n1, n2 = _circle_circle(base_centre[:1], base_radius[:1], base_centre[1:], base_radius[1:], tol)
    special = np.stack([np.zeros(2), rv.vc, _stop_velocity(rv)])
    lens = np.concatenate(
        [_nudged(pts, n1, n2, delta), _arc_extremes(base_centre, base_radius, ghat, delta), special]
    )

    parts = [lens]
    n_lines, n_circles = curves.line_point.shape[0], curves.circle_radius.shape[0]
    if n_lines:
        il, ib = np.repeat(np.arange(n_lines), 2), np.tile(np.arange(2), n_lines)
        pts, nl, nc, _ = _line_circle(
            curves.line_point[il], curves.line_dir[il], curves.line_lo[il], base_centre[ib], base_radius[ib], tol
        )
        sel = _in_rv(pts, rv, tol)
        parts.append(_nudged(pts[sel], nl[sel], nc[sel], delta))
        # The apex is a corner of an untruncated cone; the copy behind it is
        # outside that cone. Static cones share the apex 0, a candidate already.
        moving = np.any(sub.apex != 0.0, axis=1)
        parts += [sub.apex[moving], sub.apex[moving] - delta * sub.axis[moving]]
    if n_circles:
        ic, ib = np.repeat(np.arange(n_circles), 2), np.tile(np.arange(2), n_circles)
        pts, n1, n2 = _circle_circle(
            curves.circle_centre[ic], curves.circle_radius[ic], base_centre[ib], base_radius[ib], tol
        )
        sel = _in_rv(pts, rv, tol)
        parts.append(_nudged(pts[sel], n1[sel], n2[sel], delta))
        parts.append(_arc_extremes(curves.circle_centre, curves.circle_radius, ghat, delta))
    line_meets, line_ub = _line_ranges_in_rv(curves, rv, tol)
    circle_meets, circle_ub = _circles_in_rv(curves, rv, tol)
    cd = _cone_data(cones, keep)
    return _Scene(
        ghat, rv, delta, cd, _static_fan(sub), _covering_cones(cd, rv), _cone_data(cones, keep_ttc), curves,
        base_centre, base_radius,
        line_meets, line_ub, circle_meets, circle_ub, np.concatenate(parts), lens,
    )


# --------------------------------------------------------------------------
# Section 2.3.2 MV: exact maximum of |v| over RAV within the wedge
# --------------------------------------------------------------------------


def _select_fastest(points: np.ndarray, scene: _Scene, alpha: float) -> np.ndarray | None:
    """The candidate of largest |v| in RV, in the wedge and outside the union;
    speeds within SPEED_TIE_TOLERANCE are ties, won by the smaller angle to the
    goal (angles within ANGLE_TIE_TOLERANCE tie, won by the larger ghat x v:
    the velocity to the left of the goal direction; then the earlier in speed
    order). Candidates are tested in order of speed, in growing blocks, so a
    free optimum costs one small block of membership tests."""
    if points.shape[0] == 0:
        return None
    ang = _angle_to(points, scene.ghat)
    ok = _in_rv(points, scene.rv) & (ang <= alpha + _WEDGE_TOLERANCE)
    points, ang = points[ok], ang[ok]
    if scene.fan is not None and points.shape[0] > 64:
        # Candidates _free rejects first are never chosen: not worth sorting.
        out = ~_fan_hits(points, scene.fan)
        points, ang = points[out], ang[out]
    speed = _norm(points)
    order = np.argsort(-speed, kind="stable")
    points, speed, ang = points[order], speed[order], ang[order]
    start, block = 0, 64
    while start < points.shape[0]:
        stop = min(start + block, points.shape[0])
        free = _free(points[start:stop], scene)
        if free.any():
            first = start + int(np.argmax(free))
            band_end = int(np.searchsorted(-speed, -(speed[first] - SPEED_TIE_TOLERANCE), side="right"))
            band = np.arange(first, band_end)
            band = band[np.argsort(ang[band], kind="stable")]
            # The first free candidate bounds the angle search: only smaller
            # angles can beat it.
            band = band[ang[band] <= ang[first] + ANGLE_TIE_TOLERANCE]
            for i in range(0, band.shape[0], 256):  # blocks in angle order; stops at the first free one
                idx = band[i : i + 256]
                free = _free(points[idx], scene)
                if free.any():
                    # The angle ties of the first free one, left of the goal direction first.
                    lead = idx[int(np.argmax(free))]
                    tied = band[ang[band] <= ang[lead] + ANGLE_TIE_TOLERANCE]
                    tied = tied[_free(points[tied], scene)]
                    return points[tied[int(np.argmax(_cross(scene.ghat, points[tied])))]]
            return points[first]
        start, block = stop, min(2 * block, 8192)
    return None


def _wedge_rays(ghat: np.ndarray, alpha: float) -> np.ndarray:
    if alpha >= np.pi:
        return np.zeros((0, 2))
    if alpha <= 0.0:
        return ghat[None, :]
    return np.stack([_rotate(ghat, alpha), _rotate(ghat, -alpha)])


def _wedge_candidates(scene: _Scene, alpha: float) -> np.ndarray:
    """Vertices on the wedge edges: with every cone curve and RV circle."""
    rays = _wedge_rays(scene.ghat, alpha)
    if rays.shape[0] == 0:
        return np.zeros((0, 2))
    c, rv, delta, tol = scene.curves, scene.rv, scene.delta, 10.0 * scene.delta
    nw = rays.shape[0]
    zeros = np.zeros((nw, 2))
    parts = []
    # Rays of static cones start at the origin like the wedge edges: they meet
    # only there, and the origin is a candidate already.
    moving = np.flatnonzero(np.any(c.line_point != 0.0, axis=1))
    n_lines = moving.shape[0]
    if n_lines:
        iw, il = np.repeat(np.arange(nw), n_lines), moving[np.tile(np.arange(n_lines), nw)]
        pts, nw_, nl, along = _line_line(
            zeros[iw], rays[iw], np.zeros(iw.shape), c.line_point[il], c.line_dir[il], c.line_lo[il], tol
        )
        sel = _in_rv(pts, rv, tol)
        parts.append(_nudged(pts[sel], nw_[sel], nl[sel], delta, along[sel]))
    centres = np.concatenate([scene.base_centre, c.circle_centre])
    radii = np.concatenate([scene.base_radius, c.circle_radius])
    iw, ic = np.repeat(np.arange(nw), radii.shape[0]), np.tile(np.arange(radii.shape[0]), nw)
    pts, nw_, nc, along = _line_circle(zeros[iw], rays[iw], np.zeros(iw.shape), centres[ic], radii[ic], tol)
    sel = _in_rv(pts, rv, tol)
    parts.append(_nudged(pts[sel], nw_[sel], nc[sel], delta, along[sel]))
    return np.concatenate(parts)


def _pair_blocks(n: int, square: int | None = None):
    """Index pairs (i < j) among n items, or all (i, j) of n x square, in
    blocks of at most _BLOCK pairs."""
    if square is None:
        i, j = np.triu_indices(n, 1)
    else:
        i, j = np.repeat(np.arange(n), square), np.tile(np.arange(square), n)
    for s in range(0, i.shape[0], _BLOCK):
        yield i[s : s + _BLOCK], j[s : s + _BLOCK]


def _line_pair_blocks(points: np.ndarray):
    """Pairs (i, j) of rays that can cross away from a shared apex. Rays from
    one apex meet only there (the apex is a candidate already), so the rays of
    all static cones, apex 0, are never paired with each other: with static
    obstacles this quadratic step vanishes."""
    at_zero = np.all(points == 0.0, axis=1)
    zero, other = np.flatnonzero(at_zero), np.flatnonzero(~at_zero)
    for i, j in _pair_blocks(zero.shape[0], other.shape[0]):
        yield zero[i], other[j]
    for i, j in _pair_blocks(other.shape[0]):
        a, b = other[i], other[j]
        distinct = np.any(points[a] != points[b], axis=1)
        yield a[distinct], b[distinct]


def _cover_depth(cd: _ConeData, x: float, y: float) -> np.ndarray:
    """(M,) [m/s] how deep the velocity (x, y) lies in each untruncated VO_i
    of ``cd``: its distance to the boundary when inside (> 0), and when
    outside minus a lower bound of its distance to the cone (the distance to
    the edge lines; the boundary line for a robot inside). The formulas of
    ``_disc_inside_some_cone``."""
    wx, wy = x - cd.ux, y - cd.uy
    b = cd.x0x * wx + cd.x0y * wy
    cr = np.abs(cd.x0x * wy - cd.x0y * wx)
    d2 = cd.x0x * cd.x0x + cd.x0y * cd.x0y
    cone = (cd.radius * -b - np.sqrt(np.maximum(cd.gap, 0.0)) * cr) / d2
    return np.where(cd.gap <= 0.0, -b / np.sqrt(d2), cone)


def _uncovered_pairs(
    scene: _Scene, lp: np.ndarray, ld: np.ndarray, llo: np.ndarray, cc: np.ndarray, cr: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The curve pairs (line-line, line-circle, circle-circle; (K, 2) index
    arrays, sorted, i < j within one kind) that meet in a quadtree cell of
    RV no single cone covers.

    A vertex in a cell that lies, with a margin far above rounding and the
    nudge, inside one open VO_i is not free, nor are its nudged copies: the
    pairs that meet only in such cells, or outside RV, can be skipped. Every
    other pair of the full enumeration is kept, so the free vertices are
    the same. Cells are squares; a curve is listed for a cell when it passes
    within its circumscribed circle."""
    rv, tol = scene.rv, 10.0 * scene.delta
    margin = 1e-9 * rv.scale + 2.0 * scene.delta
    cd = scene.cd
    d2 = cd.x0x * cd.x0x + cd.x0y * cd.x0y
    usable = (d2 > 0.0) & (cd.radius > 0.0) & ((cd.gap <= 0.0) | np.isinf(cd.horizon))
    cones = _ConeData(*(a[usable] for a in cd[:-1]), cd.horizon)
    centre, radius = _rv_bounding_disc(rv)
    n_lines, n_circles = lp.shape[0], cr.shape[0]
    at_zero = np.all(lp == 0.0, axis=1)
    stack = [(float(centre[0]), float(centre[1]), radius + 2.0 * tol + margin,
              np.arange(n_lines), np.arange(n_circles), np.arange(cones.radius.shape[0]), 0)]
    ll, lc, cc_ = [], [], []
    while stack:
        x, y, half, li, ci, ko, level = stack.pop()
        reach = half * math.sqrt(2.0)
        if ko.shape[0]:
            sub = _ConeData(*(a[ko] for a in cones[:-1]), cones.horizon)
            depth = _cover_depth(sub, x, y)
            if np.any(depth >= reach + margin):
                continue
            ko = ko[depth > -(reach + margin)]
        if li.shape[0]:
            px, py, dx, dy = lp[li, 0], lp[li, 1], ld[li, 0], ld[li, 1]
            t = np.maximum(llo[li], dx * (x - px) + dy * (y - py))
            qx, qy = px + t * dx - x, py + t * dy - y
            li = li[np.sqrt(qx * qx + qy * qy) <= reach + tol]
        if ci.shape[0]:
            mx, my = cc[ci, 0] - x, cc[ci, 1] - y
            ci = ci[np.abs(np.sqrt(mx * mx + my * my) - cr[ci]) <= reach + tol]
        work = _pair_count(at_zero[li], ci.shape[0])
        if work == 0:
            continue
        if work <= _LEAF_PAIRS or level >= _GRID_DEPTH:
            i, j = np.triu_indices(li.shape[0], 1)
            ll.append(np.stack([li[i], li[j]], axis=1))
            lc.append(np.stack([np.repeat(li, ci.shape[0]), np.tile(ci, li.shape[0])], axis=1))
            i, j = np.triu_indices(ci.shape[0], 1)
            cc_.append(np.stack([ci[i], ci[j]], axis=1))
            continue
        q = 0.5 * half
        for sx, sy in ((-q, -q), (q, -q), (-q, q), (q, q)):
            stack.append((x + sx, y + sy, q, li, ci, ko, level + 1))

    def unique(parts: list[np.ndarray], n: int) -> np.ndarray:
        if not parts:
            return np.zeros((0, 2), dtype=np.intp)
        codes = np.unique(np.concatenate(parts) @ np.array([max(n, 1), 1]))
        return np.stack([codes // max(n, 1), codes % max(n, 1)], axis=1)

    return unique(ll, n_lines), unique(lc, max(n_circles, 1)), unique(cc_, n_circles)


def _pair_count(static_lines: np.ndarray, n_circles: int) -> int:
    """How many curve pairs the pairwise step forms: rays from the origin
    are paired with the other rays only, every other pair is formed."""
    nz = int(np.count_nonzero(static_lines))
    no = static_lines.shape[0] - nz
    return nz * no + no * (no - 1) // 2 + static_lines.shape[0] * n_circles + n_circles * (n_circles - 1) // 2


def _line_pairs_in_order(lp: np.ndarray, pairs: np.ndarray):
    """The pairs of ``_line_pair_blocks`` that are among ``pairs`` (sorted,
    i < j), in its order: static rays first (paired only with moving ones),
    then moving pairs with distinct apexes."""
    at_zero = np.all(lp == 0.0, axis=1)
    a, b = pairs[:, 0], pairs[:, 1]
    za, zb = at_zero[a], at_zero[b]
    mixed = za != zb
    z, o = np.where(za, a, b)[mixed], np.where(za, b, a)[mixed]
    order = np.lexsort((o, z))
    yield z[order], o[order]
    moving = ~za & ~zb
    a, b = a[moving], b[moving]
    distinct = np.any(lp[a] != lp[b], axis=1)
    yield a[distinct], b[distinct]


def _pairwise_vertices(scene: _Scene, floor: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices where two cone curves cross inside RV faster than ``floor``,
    with their two normals. Curves that cannot get faster than the floor
    within RV are left out first, which keeps this quadratic step small."""
    c, rv, delta = scene.curves, scene.rv, scene.delta
    tol = 10.0 * delta
    lines = np.flatnonzero(scene.line_meets & (scene.line_ub > floor + tol))
    circles = np.flatnonzero(scene.circle_meets & (scene.circle_ub > floor + tol))
    found: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = [(np.zeros((0, 2)),) * 3]

    def keep(pts: np.ndarray, n1: np.ndarray, n2: np.ndarray) -> None:
        sel = _in_rv(pts, rv, tol) & (_norm(pts) > floor)
        if sel.any():
            found.append((pts[sel], n1[sel], n2[sel]))

    lp, ld, llo = c.line_point[lines], c.line_dir[lines], c.line_lo[lines]
    cc, cr = c.circle_centre[circles], c.circle_radius[circles]
    n_pairs = _pair_count(np.all(lp == 0.0, axis=1), circles.shape[0])
    if n_pairs == 0:
        return found[0]
    if n_pairs > _GRID_MIN_PAIRS:
        ll, lc, ccp = _uncovered_pairs(scene, lp, ld, llo, cc, cr)
        line_pairs = _line_pairs_in_order(lp, ll)
        line_circle_pairs = [(lc[s : s + _BLOCK, 0], lc[s : s + _BLOCK, 1]) for s in range(0, lc.shape[0], _BLOCK)]
        circle_pairs = [(ccp[s : s + _BLOCK, 0], ccp[s : s + _BLOCK, 1]) for s in range(0, ccp.shape[0], _BLOCK)]
    else:
        line_pairs = _line_pair_blocks(lp)
        line_circle_pairs = _pair_blocks(lines.shape[0], circles.shape[0])
        circle_pairs = _pair_blocks(circles.shape[0])
    for i, j in line_pairs:
        pts, n1, n2, _ = _line_line(lp[i], ld[i], llo[i], lp[j], ld[j], llo[j], tol)
        keep(pts, n1, n2)
    for i, j in line_circle_pairs:
        pts, n1, n2, _ = _line_circle(lp[i], ld[i], llo[i], cc[j], cr[j], tol)
        keep(pts, n1, n2)
    for i, j in circle_pairs:
        pts, n1, n2 = _circle_circle(cc[i], cr[i], cc[j], cr[j], tol)
        keep(pts, n1, n2)
    pts, n1, n2 = (np.concatenate(parts) for parts in zip(*found))
    return pts, n1, n2


def _pairwise_candidates(scene: _Scene, alpha: float, floor: float, memo: dict) -> np.ndarray:
    """Nudged cone-cone vertices faster than ``floor`` within the wedge.

    ``memo`` is owned by one MV call: the vertices do not depend on the wedge,
    so those formed for a lower floor are filtered instead of formed again
    when the wedge is widened."""
    if "pairs" not in memo or memo["pairs"][0] > floor:
        memo["pairs"] = (floor, *_pairwise_vertices(scene, floor))
    _, pts, n1, n2 = memo["pairs"]
    if pts.shape[0] == 0:
        return pts
    sel = (_norm(pts) > floor) & (_angle_to(pts, scene.ghat) <= alpha + 1e-6)
    return _nudged(pts[sel], n1[sel], n2[sel], scene.delta)


def _fastest_in_wedge(
    scene: _Scene, alpha: float, known_empty: float = -1.0, memo: dict | None = None
) -> np.ndarray | None:
    """The exact MV optimum for one wedge half-angle, or None if the wedge
    holds no RAV velocity.

    The maximum of |v| over the closed region RV & wedge minus the open union
    lies on its boundary, at a vertex (two of: RV circles, wedge rays, cone
    edges, truncation circles) or at the farthest point of a circle arc: |v|
    has no interior maximum along a line. Cheap candidates (a cone curve with
    an RV circle or a wedge ray, arc extremes, apexes, 0) are tested first;
    their best speed then bounds which cone-cone crossings are worth forming.

    ``known_empty`` [rad]: a narrower wedge already found to hold no RAV
    velocity; candidates inside it are skipped (the search is complete, so
    none of them is free). ``memo``: shared by the calls of one MV decision.
    """
    memo = {} if memo is None else memo

    def fresh(points: np.ndarray) -> np.ndarray:
        if known_empty < 0.0:
            return points
        return points[_angle_to(points, scene.ghat) > known_empty - 1e-9]

    cheap = fresh(np.concatenate([scene.fixed, _wedge_candidates(scene, alpha)]))
    best = _select_fastest(cheap, scene, alpha)
    floor = -np.inf if best is None else float(_norm(best))
    pairs = fresh(_pairwise_candidates(scene, alpha, floor, memo))
    if pairs.shape[0] == 0:
        return best
    if best is not None:
        pairs = np.concatenate([best[None, :], pairs])
    return _select_fastest(pairs, scene, alpha)


# --------------------------------------------------------------------------
# Fallbacks
# --------------------------------------------------------------------------


def _choice(velocity: np.ndarray, strategy: str, fallback: str, half_angle: float) -> VOChoice:
    v = np.array(velocity, dtype=float)
    return VOChoice(v, strategy, fallback, float(half_angle), float(_norm(v)))


def _fallback(
    strategy: str, scene: _Scene, exact: list[np.ndarray], n_headings: int, n_speeds: int
) -> VOChoice:
    """Fallback 2 (max time to collision), else fallback 3 (stop)."""
    rv = scene.rv
    samples = reachable_velocity_samples(rv.vc, rv.vmax, rv.reach, 1.0, n_headings=n_headings, n_speeds=n_speeds)
    candidates = np.concatenate([samples, scene.lens, *[e.reshape(-1, 2) for e in exact]])
    candidates = candidates[_in_rv(candidates, rv)]
    if candidates.shape[0]:
        ttc = _min_collision_time(candidates, scene.cd_ttc)
        if not np.any(np.isnan(ttc)):
            best = ttc.max()
            tied = ttc == best if np.isinf(best) else ttc >= best * (1.0 - 1e-9)
            idx = np.flatnonzero(tied)
            pick = idx[int(np.argmax(_dot(candidates[idx], scene.ghat)))]
            return _choice(candidates[pick], strategy, "max_ttc", np.pi)
    return _choice(_stop_velocity(rv), strategy, "stop", np.pi)


def _check_count(n: int, name: str) -> int:
    if int(n) < 1:
        raise ValueError(f"{name} must be >= 1, got {n!r}")
    return int(n)


# --------------------------------------------------------------------------
# Section 2.3.1 TG
# --------------------------------------------------------------------------


def _ray_breakpoints(ghat: np.ndarray, cones: Cones) -> np.ndarray:
    """(N, 4) [m/s] speeds s where the line s * ghat crosses the boundary of
    each VO_i (its two edge lines, its truncation circle); +inf where none."""
    apex = cones.apex
    directions = cones.edge_directions()  # (N, 2, 2)
    den = _cross(ghat, directions)
    num = _cross(apex[:, None, :], directions)
    ok = np.abs(den) > _PARALLEL
    edge = np.where(ok, num / np.where(ok, den, 1.0), np.inf)
    centres, radii = cones.truncation_circles()
    beta = _dot(centres, ghat)
    disc = radii * radii - _cross(ghat, centres) ** 2
    root = np.sqrt(np.maximum(disc, 0.0))
    has = cones.truncated & (disc >= 0.0)
    circle = np.where(has[:, None], np.stack([beta - root, beta + root], axis=1), np.inf)
    return np.sort(np.concatenate([edge, circle], axis=1), axis=1)


def _excluded_speeds(ghat: np.ndarray, cones: Cones, cd: _ConeData) -> tuple[np.ndarray, np.ndarray]:
    """Open intervals (lo, hi) of s with s * ghat in some VO_i. Between two
    consecutive breakpoints membership is constant, so one exact test at an
    interior point classifies each piece."""
    n = cones.n
    bps = _ray_breakpoints(ghat, cones)
    lo = np.concatenate([np.full((n, 1), -np.inf), bps], axis=1)
    hi = np.concatenate([bps, np.full((n, 1), np.inf)], axis=1)
    valid = (lo < hi) & (lo < np.inf)
    fin_lo, fin_hi = np.isfinite(lo), np.isfinite(hi)
    with np.errstate(invalid="ignore"):
        mid = np.where(
            fin_lo & fin_hi,
            0.5 * (lo + hi),
            np.where(fin_hi, hi - (1.0 + np.abs(hi)), np.where(fin_lo, lo + (1.0 + np.abs(lo)), 0.0)),
        )
    mid = np.where(valid, mid, 0.0)
    wx, wy = mid * ghat[0] - cd.ux[:, None], mid * ghat[1] - cd.uy[:, None]
    hit = _hit_kernel(
        wx, wy, cd.x0x[:, None], cd.x0y[:, None], cd.radius[:, None], cd.gap[:, None], cd.horizon
    ) & valid
    return lo[hit], hi[hit]


def _fastest_on_ray(ghat: np.ndarray, rv: _RV, cones: Cones, cd: _ConeData) -> float | None:
    """The largest admissible s in RV cut by the ray, or None.

    The admissible set is [s_lo, s_hi] minus a union of open intervals: its
    maximum is s_hi or the left end of the merged interval covering s_hi.
    The top few analytic answers are verified, with nudged copies, by the
    same membership test as in_union, so the answer is never in the union.
    """
    along = float(_dot(ghat, rv.vc))
    disc = rv.reach * rv.reach - float(_cross(ghat, rv.vc)) ** 2
    if disc < -(rv.tol * rv.tol):
        return None
    root = np.sqrt(max(disc, 0.0))
    s_lo, s_hi = max(0.0, along - root), min(rv.vmax, along + root)
    if s_lo > s_hi + rv.tol:
        return None
    s_hi = max(s_hi, s_lo)
    lo, hi = _excluded_speeds(ghat, cones, cd)
    use = (hi > s_lo) & (lo < s_hi)
    lo, hi = lo[use], hi[use]
    if lo.shape[0]:
        order = np.argsort(lo, kind="stable")
        lo, hi = lo[order], hi[order]
        reach = np.maximum.accumulate(hi)
        # Touching intervals merge: the single point between them is dropped.
        starts = np.concatenate([[True], lo[1:] > reach[:-1]])
        first = np.flatnonzero(starts)
        comp_lo, comp_hi = lo[first], np.maximum.reduceat(hi, first)
    else:
        comp_lo = comp_hi = np.zeros(0)
    analytic = np.concatenate([[s_hi, s_lo], comp_lo, comp_hi])
    analytic = analytic[(analytic >= s_lo) & (analytic <= s_hi)]
    covered = ((comp_lo[None, :] < analytic[:, None]) & (analytic[:, None] < comp_hi[None, :])).any(axis=1)
    analytic = np.unique(analytic[~covered])[::-1][:4]
    if analytic.shape[0] == 0:
        return None
    delta = _NUDGE * rv.scale
    offsets = np.array([0.0, -1.0, 1.0, -8.0, 8.0]) * delta
    s = np.clip((analytic[:, None] + offsets[None, :]).reshape(-1), s_lo, s_hi)
    vel = s[:, None] * ghat
    ok = _in_rv(vel, rv) & ~_any_hit(vel, cd)
    if not ok.any():
        return None
    return float(s[ok].max())


def to_goal(
    position: np.ndarray,
    goal: np.ndarray,
    v_current: np.ndarray,
    max_speed: float,
    max_accel: float,
    dt: float,
    cones: Cones,
    *,
    n_headings: int = 72,
    n_speeds: int = 8,
) -> VOChoice:
    """To Goal strategy (section 2.3.1 TG): the fastest RAV velocity (Eq. 4) on
    the ray from the robot towards the goal, v = s * unit(goal - p), s >= 0.

    Exact: RV cuts the ray in an interval of s; every VO_i removes open
    s-intervals found from the analytic crossings of the ray with its edges and
    truncation circle. The maximum of the closed admissible set is returned
    (boundary points are admissible because VO_i is open), checked with the
    membership test of ``in_union``. With nothing admissible on the ray the
    choice falls through to the max-time-to-collision fallback, then "stop".
    At the goal the ray follows v_current, or +x at rest.

    position, goal: (2,) [m]; v_current: (2,) [m/s]; max_speed [m/s];
    max_accel [m/s^2]; dt [s]; cones: from ``velocity_obstacles`` at position.
    n_headings, n_speeds: RV sampling of the fallback.
    """
    p, g = _vector(position, "position"), _vector(goal, "goal")
    rv = _make_rv(v_current, max_speed, max_accel, dt)
    n_headings, n_speeds = _check_count(n_headings, "n_headings"), _check_count(n_speeds, "n_speeds")
    ghat = _goal_direction(p, g, rv.vc)
    if _rv_is_empty(rv):
        return _choice(_stop_velocity(rv), "tg", "stop", np.pi)
    centre, radius = _rv_bounding_disc(rv)
    keep = _cone_meets_disc(cones, centre, radius, use_horizon=True)
    sub = Cones(
        cones.apex[keep], cones.axis[keep], cones.half_angle[keep], cones.distance[keep],
        cones.radius[keep], cones.relative_position[keep], cones.horizon,
    )
    s = _fastest_on_ray(ghat, rv, sub, _cone_data(sub))
    if s is not None:
        return _choice(s * ghat, "tg", "none", 0.0)
    scene = _build_scene(ghat, rv, cones)
    blocked = _disc_inside_some_cone(cones, *_rv_bounding_disc(rv), 1e-9 * rv.scale)
    best = None if blocked else _fastest_in_wedge(scene, np.pi)
    return _fallback("tg", scene, [] if best is None else [best], n_headings, n_speeds)


def max_velocity(
    position: np.ndarray,
    goal: np.ndarray,
    v_current: np.ndarray,
    max_speed: float,
    max_accel: float,
    dt: float,
    cones: Cones,
    *,
    half_angle: float,
    widen_step: float = np.pi / 12,
    accept_stop: bool = True,
    n_headings: int = 72,
    n_speeds: int = 8,
) -> VOChoice:
    """Maximum Velocity strategy (section 2.3.2 MV): among RAV velocities
    (Eq. 4) whose direction is within +-half_angle of the goal direction, the
    one of largest |v|; speeds within SPEED_TIE_TOLERANCE tie and the smaller
    angle to the goal wins. The zero velocity (stop) is a valid candidate of
    every wedge; with ``accept_stop=False`` a wedge whose best RAV velocity is
    a stop (speed <= SPEED_TIE_TOLERANCE) counts as empty and is widened, so a
    robot at rest in front of a wide obstacle does not stay at rest.

    Exact: the optimum is a vertex of the region or the farthest point of one
    of its circle arcs (see ``_fastest_in_wedge``); cones that cannot meet RV
    are pruned before any pairwise intersection.

    Fallbacks: an empty wedge is widened by ``widen_step`` up to pi (the whole
    RV), "widened"; an empty RAV gives the max-time-to-collision velocity,
    "max_ttc"; failing that, "stop". At the goal the wedge is centred on
    v_current, or +x at rest.

    position, goal: (2,) [m]; v_current: (2,) [m/s]; max_speed [m/s];
    max_accel [m/s^2]; dt [s]; cones: from ``velocity_obstacles`` at position;
    half_angle, widen_step: [rad], >= 0 and > 0.
    """
    p, g = _vector(position, "position"), _vector(goal, "goal")
    rv = _make_rv(v_current, max_speed, max_accel, dt)
    alpha = _nonnegative(half_angle, "half_angle")
    step = _nonnegative(widen_step, "widen_step")
    if step <= 0.0:
        raise ValueError("widen_step must be > 0")
    n_headings, n_speeds = _check_count(n_headings, "n_headings"), _check_count(n_speeds, "n_speeds")
    alpha = min(alpha, np.pi)
    ghat = _goal_direction(p, g, rv.vc)
    if _rv_is_empty(rv):
        return _choice(_stop_velocity(rv), "mv", "stop", np.pi)
    scene = _build_scene(ghat, rv, cones)
    if _disc_inside_some_cone(cones, *_rv_bounding_disc(rv), 1e-9 * rv.scale):
        return _fallback("mv", scene, [], n_headings, n_speeds)

    def found(v: np.ndarray | None) -> bool:
        return v is not None and (accept_stop or float(_norm(v)) > SPEED_TIE_TOLERANCE)

    memo: dict = {}
    best = _fastest_in_wedge(scene, alpha, memo=memo)
    if found(best):
        return _choice(best, "mv", "none", alpha)
    # A failed wedge has no RAV velocity at all, not even a stop, when best is None.
    empty = alpha if best is None else -1.0
    whole = _fastest_in_wedge(scene, np.pi, empty, memo) if alpha < np.pi else best
    if whole is None:
        return _fallback("mv", scene, [], n_headings, n_speeds)
    if not found(whole):
        # RAV holds nothing but a stop: that is the fastest of the whole RV.
        return _choice(whole, "mv", "widened", np.pi)
    # The whole RV holds a RAV velocity, so some widened wedge does: the
    # narrowest one is wanted.
    widened = alpha + step
    while widened < np.pi:
        best = _fastest_in_wedge(scene, widened, empty, memo)
        if found(best):
            return _choice(best, "mv", "widened", widened)
        if best is None:
            empty = widened
        widened += step
    return _choice(whole, "mv", "widened", np.pi)
