"""Fixed, seeded scenes of N obstacles and a timer of one planner step.

What ``python -m research.bench`` imports to measure how the per-step cost of
a planner grows with the number of obstacles. Wall-clock timing lives here
and in the bench command, never in the tests.

- ``scene(n, moving, seed)``: one Observation of a robot in the middle of n
  random non-overlapping discs (radius 0.1-0.3 m) at a moderate density,
  heading at cruise speed towards a goal; ``moving`` gives every disc a
  velocity of up to 0.4 m/s.
- ``planner_state(planner, obs, rng, mode)``: the state a planner steps from,
  optionally forced into one of its modes (``"mvvo"`` for IAPF-MVVO).
- ``time_step(planner, obs, state, repeats)``: the wall time of each of
  ``repeats`` calls ``planner.step(obs, state)`` [us].

Example::

    obs, rng = scene(1000, moving=True, seed=0)
    state = planner_state(planner, obs, rng, mode="mvvo")
    us = time_step(planner, obs, state, repeats=200)
    print(np.median(us), np.percentile(us, [10, 90]))
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any

import numpy as np

from research.planners.base import Observation, Planner

ROBOT_RADIUS = 0.2  # [m]
MAX_SPEED = 0.5  # [m/s]
MAX_ACCEL = 1.0  # [m/s^2]
DT = 0.05  # [s]
RADIUS_RANGE = (0.1, 0.3)  # [m] obstacle radii, uniform
MAX_OBSTACLE_SPEED = 0.4  # [m/s] moving variant: speeds uniform in the disc of this radius
# One disc per grid cell of this side [m], jittered inside its cell: discs
# never overlap and cover about 10 % of the area (mean disc area 0.136 m^2).
CELL = 1.2
FILL = 0.8  # fraction of the cells that hold a disc
CLEAR = 1.0  # [m] no disc within this of the robot or of the goal
GOAL_DISTANCE = 5.0  # [m] from the robot, along +x (at most 0.4 of the box side)


def scene(n: int, moving: bool = False, seed: int = 0) -> tuple[Observation, np.random.Generator]:
    """A robot at the origin among ``n`` discs, and a generator for the
    planner's ``reset`` (seeded from ``seed`` too).

    The discs fill a square box of side about CELL * sqrt(n / FILL) centred
    on the robot, one per occupied cell, so the density stays the same at
    every n (small n: the box grows until n / FILL cells are clear of the
    robot and the goal). The robot moves at 0.6 max_speed towards a
    goal GOAL_DISTANCE (at most 0.4 box side) along +x, turned 20 degrees
    off the goal line so the reachable set is not symmetric about it. The
    same (n, moving, seed) always gives the same scene.
    """
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    rng = np.random.default_rng([seed, n, int(moving)])
    side = max(3, math.ceil(math.sqrt(n / FILL)))
    while True:  # small n: grow the box until the cells clear of robot and goal hold the discs
        box = side * CELL
        goal = np.array([min(GOAL_DISTANCE, 0.4 * box), 0.0])
        # Cell centres of a side x side grid centred on the robot; cells too
        # close to the robot or the goal stay empty.
        ticks = (np.arange(side) - (side - 1) / 2.0) * CELL
        gx, gy = np.meshgrid(ticks, ticks)
        cells = np.column_stack([gx.ravel(), gy.ravel()])
        reach = CLEAR + CELL / math.sqrt(2.0) + ROBOT_RADIUS
        cells = cells[(np.hypot(*cells.T) > reach) & (np.hypot(*(cells - goal).T) > reach)]
        if cells.shape[0] >= n / FILL:
            break
        side += 1
    cells = cells[rng.permutation(cells.shape[0])[:n]]
    radii = rng.uniform(*RADIUS_RANGE, n)
    room = CELL / 2.0 - radii - 1e-3  # the disc stays strictly inside its cell
    centers = cells + rng.uniform(-1.0, 1.0, (n, 2)) * room[:, None]
    if moving:
        speed = MAX_OBSTACLE_SPEED * np.sqrt(rng.random(n))
        heading = rng.uniform(-np.pi, np.pi, n)
        velocities = speed[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])
    else:
        velocities = np.zeros((n, 2))
    off = math.radians(20.0)
    velocity = 0.6 * MAX_SPEED * np.array([math.cos(off), math.sin(off)])
    obs = Observation(
        time=0.0,
        dt=DT,
        position=np.zeros(2),
        velocity=velocity,
        radius=ROBOT_RADIUS,
        max_speed=MAX_SPEED,
        max_accel=MAX_ACCEL,
        goal=goal,
        goal_tolerance=0.1,
        obstacle_centers=centers,
        obstacle_radii=radii,
        obstacle_velocities=velocities,
        obstacle_groups=np.arange(n),
        bounds=np.array([-box / 2, -box / 2, box / 2, box / 2]),
    )
    return obs, np.random.default_rng([seed, n, int(moving), 1])


def planner_state(planner: Planner, obs: Observation, rng: np.random.Generator, mode: str | None = None) -> Any:
    """The state ``planner`` steps from in ``obs``.

    ``planner.reset`` except for IAPF-SA, whose reset averages |F| over a
    workspace grid (minutes at n = 10000): its IAPF-mode state is built
    directly, with |F_avg| left NaN (read only once it anneals). ``mode``:
    None for the planner's first mode, or "mvvo" to put IAPF-MVVO in MVVO
    mode, entered at ``obs.time`` so that the dwell keeps it there.
    """
    from research.planners.iapf_sa import IAPFSA, IAPFSAState
    from research.planners.iapf_mvvo import IAPFMVVO
    from research.maths.stuck import StuckDetector

    if isinstance(planner, IAPFSA):
        state = IAPFSAState("iapf", StuckDetector(planner.stuck_cfg, obs.dt).reset(obs.position), None, math.nan, rng)
    else:
        state = planner.reset(obs, rng)
    if mode is None or mode == planner.modes[0]:
        return state
    if isinstance(planner, IAPFMVVO) and mode == "mvvo":
        return replace(state, mode="mvvo", trapped_at=None, mvvo_since=obs.time)
    raise ValueError(f"planner {planner.name!r} cannot be put in mode {mode!r}")


def time_step(planner: Planner, obs: Observation, state: Any, repeats: int = 100, warmup: int = 3) -> np.ndarray:
    """Wall time [us] of each of ``repeats`` calls ``planner.step(obs, state)``,
    after ``warmup`` untimed calls. Every call starts from the same state, so
    each times the same decision. Returns (repeats,) float."""
    for _ in range(warmup):
        planner.step(obs, state)
    out = np.empty(repeats)
    clock = time.perf_counter_ns
    for i in range(repeats):
        t0 = clock()
        planner.step(obs, state)
        out[i] = (clock() - t0) * 1e-3
    return out
