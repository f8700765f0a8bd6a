"""Small vector and disc geometry shared by the planners and the loop.

All functions are pure and vectorised over obstacles: positions (N, 2) [m],
radii (N,) [m].
"""

from __future__ import annotations

import numpy as np


def norm(v: np.ndarray) -> np.ndarray:
    """Euclidean length over the last axis: (..., 2) -> (...)."""
    return np.sqrt(np.sum(np.square(v), axis=-1))


def unit(v: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    """v / |v| over the last axis; rows of zero length become ``fallback``
    (zeros when not given) instead of NaN."""
    v = np.asarray(v, dtype=float)
    n = norm(v)[..., None]
    safe = np.where(n > 0.0, n, 1.0)
    out = v / safe
    fb = np.zeros_like(v) if fallback is None else np.broadcast_to(fallback, v.shape)
    return np.where(n > 0.0, out, fb)


def surface_distances(point: np.ndarray, centers: np.ndarray, radii: np.ndarray, radius: float) -> np.ndarray:
    """Distance between the surface of a disc of ``radius`` at ``point`` (2,)
    and the surface of each obstacle disc: (N,) [m], negative when they overlap."""
    return norm(centers - point) - radii - radius


def swept_clearance(
    rel_start: np.ndarray, rel_velocity: np.ndarray, dt: float, combined_radius: np.ndarray
) -> np.ndarray:
    """Minimum surface distance over one step of straight relative motion.

    The robot relative to obstacle i starts at ``rel_start[i]`` (N, 2) =
    p_R - c_i and moves with ``rel_velocity[i]`` (N, 2) = v_R - u_i for
    ``dt`` [s]. Returns (N,) min over s in [0, dt] of |rel_start + s w| - R_i,
    so a robot that passes through a thin obstacle within one step is caught
    even when both end points are clear.
    """
    w2 = np.sum(rel_velocity * rel_velocity, axis=1)
    s = -np.sum(rel_start * rel_velocity, axis=1) / np.where(w2 > 0.0, w2, 1.0)
    s = np.clip(np.where(w2 > 0.0, s, 0.0), 0.0, dt)
    closest = rel_start + s[:, None] * rel_velocity
    return norm(closest) - combined_radius
