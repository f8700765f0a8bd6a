"""Trajectory -> metrics (metrics.json of a run).

One function serves both the live episode and a trajectory read back from its
.rrd log, so the two can be checked against each other.
"""

from __future__ import annotations

import functools
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

METRIC_KEYS = (
    "planner", "scenario", "seed", "outcome", "reached", "time_to_goal", "sim_time",
    "path_length", "min_clearance", "collisions", "collision_step", "steps", "mode_switches",
    "time_in_mode", "step_compute_us", "optimal_path_length", "optimal_path_kind",
    "path_length_ratio", "time_ratio",
)


@dataclass(frozen=True)
class PathBound:
    """The physical limit of a scenario: no planner's path to the goal region
    can be shorter than ``length`` [m], nor faster than ``length / max_speed``.

    kind:
    - "shortest_path": a static scene; the exact shortest collision-free path
      of the robot disc among the obstacle discs (``research.world.optimal_path``),
      minus the goal tolerance (the episode ends that far from the goal: a
      lower bound as long as no inflated obstacle cuts into the tolerance
      disc, which the hand-made and procedural scenarios keep clear);
    - "straight_line": obstacles move, so no static path is the limit; the
      straight start-goal distance minus the tolerance (still a lower bound);
    - "none": no bound exists (the goal is enclosed, or lies inside an
      inflated obstacle); ``length`` is None and so are the ratios.
    waypoints (K, 2) [m]: the optimal path's tangent points, for the viewer.
    """

    length: float | None
    kind: str
    waypoints: np.ndarray
    reason: str = ""


def path_bound(scenario, max_edges: int | None = None) -> PathBound:
    """The ``PathBound`` of a ``research.world.scenario.Scenario``. Static scenes'
    shortest paths are kept per process (``_shortest_path``): a sweep runs
    the same scene once per planner, and the path takes 0.01-0.8 s among the
    ~115 wall discs of the traps and corridor families. A scene whose
    tangent graph would pass ``max_edges`` edges (None:
    ``research.world.optimal_path.MAX_EDGES``)
    (memory: many discs in view of one another) gets kind "none" with that
    reason, which ``research.run`` logs as a warning before the episode."""
    start, goal, tol = scenario.start, scenario.goal, scenario.goal_tolerance
    straight = np.vstack([start, goal])
    if scenario.n_obstacles and np.any(scenario.obstacle_velocities != 0.0):
        return PathBound(max(float(np.linalg.norm(goal - start)) - tol, 0.0), "straight_line", straight)
    inflated = scenario.obstacle_radii + scenario.robot_radius
    found = _shortest_path(*(np.ascontiguousarray(a, dtype=np.float64).tobytes()
                             for a in (start, goal, scenario.obstacle_centers, inflated)), max_edges)
    if isinstance(found, str):
        return PathBound(None, "none", np.zeros((0, 2)), found)
    length, waypoints = found
    return PathBound(max(length - tol, 0.0), "shortest_path", waypoints.copy())


@functools.lru_cache(maxsize=256)
def _shortest_path(start: bytes, goal: bytes, centers: bytes, radii: bytes,
                   max_edges: int | None = None) -> tuple[float, np.ndarray] | str:
    """``research.world.optimal_path.shortest_path`` of the arrays given by their
    float64 bytes: (length [m], waypoints (K, 2) [m]), or why there is none."""
    from research.world.optimal_path import shortest_path

    def array(b: bytes, *shape: int) -> np.ndarray:
        return np.frombuffer(b, dtype=np.float64).reshape(*shape)

    try:
        sp = shortest_path(array(start, 2), array(goal, 2), array(centers, -1, 2), array(radii, -1), max_edges)
    except ValueError as err:
        return str(err)
    if sp is None:
        return "no collision-free path from start to goal"
    return float(sp.length), np.array(sp.waypoints, dtype=np.float64)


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
    bound_length: float | None = None,
    bound_kind: str = "none",
    max_speed: float | None = None,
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
      wall-clock quantity (not in the log, which stays deterministic);
    - optimal_path_length [m], optimal_path_kind: the scenario's
      ``PathBound`` (None and "none" when there is none);
    - path_length_ratio = path_length / optimal_path_length and time_ratio =
      time_to_goal / (optimal_path_length / max_speed): how far from the
      physical limit, >= 1; None unless the goal was reached and a bound > 0
      exists.
    """
    steps = int(positions.shape[0] - 1)
    sim_time = steps * dt
    reached = outcome == "reached"
    decided = mode_index[:steps]
    counts = np.bincount(decided, minlength=len(modes)) if steps else np.zeros(len(modes), int)
    min_clear = float(np.min(clearance)) if clearance.size else math.inf
    path_length = float(np.sum(np.linalg.norm(np.diff(positions, axis=0), axis=1)))
    return {
        "planner": planner,
        "scenario": scenario,
        "seed": int(seed),
        "outcome": outcome,
        "reached": reached,
        "time_to_goal": sim_time if reached else None,
        "sim_time": sim_time,
        "path_length": path_length,
        "min_clearance": min_clear if math.isfinite(min_clear) else None,
        "collisions": int(np.count_nonzero(clearance < 0.0)),
        "collision_step": int(np.flatnonzero(clearance < 0.0)[0]) if np.any(clearance < 0.0) else None,
        "steps": steps,
        "mode_switches": int(np.count_nonzero(np.diff(decided))) if steps > 1 else 0,
        "time_in_mode": {m: float(c) * dt for m, c in zip(modes, counts)},
        "step_compute_us": float(np.median(compute_us)) if compute_us is not None and compute_us.size else None,
    } | _ratios(bound_length, bound_kind, max_speed, reached, sim_time, path_length)


def _ratios(bound, kind, max_speed, reached, sim_time, path_length) -> dict:
    ok = reached and bound is not None and bound > 0.0 and max_speed
    return {
        "optimal_path_length": bound,
        "optimal_path_kind": kind if bound is not None else "none",
        "path_length_ratio": path_length / bound if ok else None,
        "time_ratio": sim_time / (bound / max_speed) if ok else None,
    }


def episode_metrics(episode, bound: PathBound | None = None, max_speed: float | None = None) -> dict:
    """Metrics of a ``research.episode.simulate.Episode``, with the ratios to
    ``bound`` (see ``path_bound``) when it is given."""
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
        bound_length=bound.length if bound is not None else None,
        bound_kind=bound.kind if bound is not None else "none",
        max_speed=max_speed,
    )


def write_text_atomic(path: Path, text: str) -> None:
    """Write text under a temporary name and rename it: the file is either
    complete or absent, and no temporary file stays if the write fails."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    try:
        with open(tmp, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:  # a full disk, a Ctrl-C: no temporary file left either
        tmp.unlink(missing_ok=True)
        raise


def write_json_atomic(path: Path, data: dict) -> None:
    """Write JSON atomically (``write_text_atomic``)."""
    write_text_atomic(path, json.dumps(data, indent=2, sort_keys=False) + "\n")
