"""Robot and obstacle motion over one control step.

The robot is holonomic and first-order: the commanded velocity becomes its
velocity after being limited to the reachable velocities RV (section 2.3):
|v| <= max_speed and |v - v_prev| <= max_accel * dt. Position then integrates
the velocity (explicit Euler, exact for a velocity held over the step).
Obstacles keep their constant velocity.
"""

from __future__ import annotations

import numpy as np


def limit_velocity(
    command: np.ndarray, v_prev: np.ndarray, max_speed: float, max_accel: float, dt: float
) -> np.ndarray:
    """Project commanded velocities into RV: (..., 2) -> (..., 2) [m/s], each
    command against its v_prev (broadcast), as the loop does for one robot
    and IAPF-MVVO+'s evasion for many candidate commands at once.

    First the change is clipped to max_accel*dt around v_prev, then the result
    is scaled radially onto the max_speed disc. The radial scaling is the
    projection onto a convex set that holds v_prev (|v_prev| <= max_speed),
    and projections do not lengthen distances, so the acceleration bound
    still holds after it: both limits are met exactly, without iteration.
    """
    command = np.asarray(command, dtype=float)
    if not np.all(np.isfinite(command)):
        raise ValueError(f"planner returned a non-finite velocity command {command.tolist()}")
    dv = command - v_prev
    dv_max = max_accel * dt
    dv_len = np.hypot(dv[..., 0], dv[..., 1])
    over = dv_len > dv_max
    dv = np.where(over[..., None], dv * (dv_max / np.where(over, dv_len, 1.0))[..., None], dv)
    v = v_prev + dv
    speed = np.hypot(v[..., 0], v[..., 1])
    fast = speed > max_speed
    return np.where(fast[..., None], v * (max_speed / np.where(fast, speed, 1.0))[..., None], v)


def integrate(position: np.ndarray, velocity: np.ndarray, dt: float) -> np.ndarray:
    """p(t + dt) = p(t) + v dt for positions (..., 2) and velocities (..., 2)."""
    return position + velocity * dt
