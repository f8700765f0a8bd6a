"""Trajectory -> metrics (metrics.json of a run).

One function serves both the live episode and a trajectory read back from its
.rrd log, so the two can be checked against each other.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

METRIC_KEYS = (
    "planner", "scenario", "seed", "outcome", "reached", "time_to_goal", "sim_time",
    "path_length", "min_clearance", "collisions", "collision_step", "steps", "mode_switches",
    "time_in_mode", "step_compute_us",
)


def compute_metrics(
    *,
    planner: str,
    scenario: str,
    seed: int,
    outcome: str,
    dt: float,
    positions: np.ndarray,
    clearance: np.ndarray,
    mode_index: np.ndarray,
    modes: tuple[str, ...],
    compute_us: np.ndarray | None,
) -> dict:
    """Metrics of one episode of K control steps.

    positions (K+1, 2) [m]; clearance (K+1,) [m] (swept minimum per step);
    mode_index (K+1,) the planner mode at each frame (the last frame takes no
    decision and is not counted in time_in_mode); compute_us (K,) or None.
    - path_length: sum of |p_{k+1} - p_k| [m];
    - min_clearance: min of clearance, negative means penetration [m];
    - collisions: frames in contact (clearance < 0); collision_step: the
      first of them (the step whose motion made contact), None if none;
    - mode_switches: changes of mode between consecutive decisions;
    - time_in_mode: dt times the decisions taken in each mode [s];
    - step_compute_us: median planner wall time per step [us], the only
      wall-clock quantity (not in the log, which stays deterministic).
    """
    steps = int(positions.shape[0] - 1)
    sim_time = steps * dt
    reached = outcome == "reached"
    decided = mode_index[:steps]
    counts = np.bincount(decided, minlength=len(modes)) if steps else np.zeros(len(modes), int)
    min_clear = float(np.min(clearance)) if clearance.size else math.inf
    return {
        "planner": planner,
        "scenario": scenario,
        "seed": int(seed),
        "outcome": outcome,
        "reached": reached,
        "time_to_goal": sim_time if reached else None,
        "sim_time": sim_time,
        "path_length": float(np.sum(np.linalg.norm(np.diff(positions, axis=0), axis=1))),
        "min_clearance": min_clear if math.isfinite(min_clear) else None,
        "collisions": int(np.count_nonzero(clearance < 0.0)),
        "collision_step": int(np.flatnonzero(clearance < 0.0)[0]) if np.any(clearance < 0.0) else None,
        "steps": steps,
        "mode_switches": int(np.count_nonzero(np.diff(decided))) if steps > 1 else 0,
        "time_in_mode": {m: float(c) * dt for m, c in zip(modes, counts)},
        "step_compute_us": float(np.median(compute_us)) if compute_us is not None and compute_us.size else None,
    }


def episode_metrics(episode) -> dict:
    """Metrics of a ``research.simulate.Episode``."""
    return compute_metrics(
        planner=episode.planner,
        scenario=episode.scenario,
        seed=episode.seed,
        outcome=episode.outcome,
        dt=episode.dt,
        positions=episode.positions,
        clearance=episode.clearance,
        mode_index=episode.mode_index,
        modes=episode.modes,
        compute_us=episode.compute_us,
    )


def write_json_atomic(path: Path, data: dict) -> None:
    """Write JSON under a temporary name and rename it: the file is either
    complete or absent."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=2, sort_keys=False)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
