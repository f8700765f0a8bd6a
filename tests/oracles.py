"""Independent oracles for the velocity-obstacle maths, written from the
definitions and nothing else, for the tests of planners and episodes.

A velocity v of the robot (at p, radius r_R) lies in the VO of a disc (centre
c, radius r_O, velocity u; eq. 1-2) when holding v brings the two discs into
contact: |(c - p) - (v - u) t| <= r_O + r_R + margin for some t in [0, horizon].
That is a quadratic in t, solved here in closed form, one velocity at a time.
A robot already touching an inflated disc collides only by moving deeper,
(v - u) . (c - p) > 0: it may always move away or along the surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


GRAZE = 1e-9  # [-] relative to b^2: closer to tangency than this is a graze


@dataclass(frozen=True)
class Discs:
    """The obstacles as the robot at ``position`` sees them."""

    position: np.ndarray  # (2,) [m]
    radius: float  # [m] the robot's
    centers: np.ndarray  # (N, 2) [m]
    radii: np.ndarray  # (N,) [m]
    velocities: np.ndarray  # (N, 2) [m/s]
    horizon: float  # [s] inf: untruncated cones
    margin: float  # [m]


def velocity_obstacles(position, radius, centers, radii, velocities, horizon=None, margin=0.0) -> Discs:
    return Discs(np.asarray(position, float), float(radius), np.asarray(centers, float).reshape(-1, 2),
                 np.asarray(radii, float).reshape(-1), np.asarray(velocities, float).reshape(-1, 2),
                 math.inf if horizon is None else float(horizon), float(margin))


def time_to_collision(samples, discs: Discs) -> np.ndarray:
    """(M,) the earliest t >= 0 [s] at which holding each sampled velocity
    touches an inflated disc (inf: never), solving |x0 - w t|^2 = R^2 for
    every velocity and disc at once (x0 = c - p, w = v - u)."""
    v = np.asarray(samples, float).reshape(-1, 2)
    x0 = discs.centers - discs.position  # (N, 2)
    big_r = discs.radii + discs.radius + discs.margin
    c0 = np.sum(x0 * x0, axis=1) - big_r * big_r  # (N,) < 0: already touching
    w = v[:, None, :] - discs.velocities[None, :, :]  # (M, N, 2)
    a = np.sum(w * w, axis=2)  # |x0 - w t|^2 = a t^2 - 2 b t + |x0|^2
    b = np.sum(w * x0[None, :, :], axis=2)
    disc = b * b - a * c0[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        # A ray that only grazes the disc (within GRAZE of tangency) touches
        # without overlap: not a collision. MV and TG choose velocities on a
        # cone's edge, where rounding alone decides the sign of ``disc``.
        ahead = (a > 0.0) & (b > 0.0) & (disc > GRAZE * b * b)
        t = np.where(ahead, (b - np.sqrt(np.maximum(disc, 0.0))) / a, np.inf)
    # already touching: only moving deeper (towards the centre) collides
    t = np.where(c0[None, :] <= 0.0, np.where(b > 0.0, 0.0, np.inf), t)
    return t.min(axis=1) if t.shape[1] else np.full(len(v), np.inf)


def entry_time(v, discs: Discs) -> float:
    """``time_to_collision`` of one velocity."""
    return float(time_to_collision([v], discs)[0])


def in_union(samples, discs: Discs) -> np.ndarray:
    """Each sampled velocity lies in the union of the (truncated) cones (eq. 3)."""
    t = time_to_collision(samples, discs)
    return np.isfinite(t) & (t <= discs.horizon)


def reachable_velocity_samples(v_current, max_speed, max_accel, dt, n_headings=360, n_speeds=45) -> np.ndarray:
    """A dense polar grid over RV (eq. 4): the disc of radius max_accel dt
    around v_current, inside the disc of radius max_speed, boundaries included."""
    reach = max_accel * dt
    rho = reach * np.sqrt(np.linspace(0.0, 1.0, n_speeds))
    theta = np.linspace(0.0, 2.0 * np.pi, n_headings, endpoint=False)
    pts = np.asarray(v_current, float) + np.stack(
        [np.outer(rho, np.cos(theta)).ravel(), np.outer(rho, np.sin(theta)).ravel()], axis=1
    )
    speed = np.hypot(pts[:, 0], pts[:, 1])
    # a point beyond max_speed is pulled onto the speed circle, so RV's outer edge is sampled too
    pts = np.where((speed > max_speed)[:, None], pts * (max_speed / np.maximum(speed, 1e-300))[:, None], pts)
    keep = np.hypot(*(pts - np.asarray(v_current, float)).T) <= reach * (1.0 + 1e-12)
    return pts[keep]


def ramp_contact(v_current, target, max_speed, max_accel, dt, discs: Discs, horizon, substeps=200) -> float:
    """[s] the first sampled time at which the robot, commanded to ``target``
    from ``v_current`` step after step, is inside an inflated disc (inf: not
    within ``horizon``): each step the change of velocity is at most
    max_accel dt and the speed at most max_speed (shortened in that order),
    the velocity is held over the step, and every disc keeps its velocity.
    Sampled ``substeps`` times a step, so early by at most dt / substeps."""
    big_r = discs.radii + discs.radius + discs.margin
    v, p = np.asarray(v_current, float), discs.position.copy()
    target = np.asarray(target, float)
    for k in range(int(math.ceil(horizon / dt - 1e-9))):
        dv = target - v
        if math.hypot(*dv) > max_accel * dt:
            dv = dv * (max_accel * dt / math.hypot(*dv))
        v = v + dv
        if math.hypot(*v) > max_speed:
            v = v * (max_speed / math.hypot(*v))
        for j in range(substeps):
            s = dt * j / substeps
            t = k * dt + s
            if t >= horizon:
                return math.inf
            robot = p + v * s
            centers = discs.centers + discs.velocities * t
            if np.any(np.hypot(*(centers - robot).T) < big_r):
                return t
        p = p + v * dt
    return math.inf
