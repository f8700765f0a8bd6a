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


def entry_time(v, discs: Discs) -> float:
    """The earliest t >= 0 [s] at which holding velocity v touches an inflated disc (inf: never)."""
    best = math.inf
    for c, r, u in zip(discs.centers, discs.radii, discs.velocities):
        x0 = c - discs.position
        w = np.asarray(v, float) - u
        big_r = r + discs.radius + discs.margin
        c0 = x0 @ x0 - big_r * big_r
        a, b = w @ w, x0 @ w  # |x0 - w t|^2 = a t^2 - 2 b t + |x0|^2
        if c0 <= 0.0:
            # already touching: only moving deeper (towards the centre) collides
            if b > 0.0:
                return 0.0
            continue
        disc = b * b - a * c0
        # A ray that only grazes the disc (within GRAZE of tangency) touches
        # without overlap: not a collision. MV and TG choose velocities on a
        # cone's edge, where rounding alone decides the sign of ``disc``.
        if a == 0.0 or disc <= GRAZE * b * b or b <= 0.0:
            continue
        best = min(best, (b - math.sqrt(disc)) / a)
    return best


def time_to_collision(samples, discs: Discs) -> np.ndarray:
    return np.array([entry_time(v, discs) for v in np.asarray(samples, float).reshape(-1, 2)])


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
