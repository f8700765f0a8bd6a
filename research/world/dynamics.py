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
    max_speed and max_accel * dt must be positive (the scenario checks both).
    """
    command = np.asarray(command, dtype=float)
    if not np.all(np.isfinite(command)):
        raise ValueError(f"planner returned a non-finite velocity command {command.tolist()}")
    dv = command - v_prev
    dv_max = max_accel * dt
    # no branch per row: the factor is dv_max / |dv| where the change is out of
    # reach and exactly 1 (x / x) where it is not; the same for the speed
    dv_len = np.hypot(dv[..., 0], dv[..., 1])
    v = v_prev + dv * np.minimum(1.0, dv_max / np.maximum(dv_len, dv_max))[..., None]
    speed = np.hypot(v[..., 0], v[..., 1])
    return v * np.minimum(1.0, max_speed / np.maximum(speed, max_speed))[..., None]


def integrate(position: np.ndarray, velocity: np.ndarray, dt: float) -> np.ndarray:
    """p(t + dt) = p(t) + v dt for positions (..., 2) and velocities (..., 2)."""
    return position + velocity * dt
