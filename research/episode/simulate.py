"""The simulation loop: scenario + planner -> episode. The only place time advances.

Each step k, at time t_k = k dt:
1. observe the world (robot state, obstacle positions, radii, velocities, goal);
2. call the planner: command, next planner state, diagnostics;
3. limit the command to the reachable velocities RV and integrate the robot;
4. move the obstacles at their constant velocities;
5. check termination: collision (swept over the step), reached, stuck, timeout.

Frame k holds the world at t_k and the decision taken there; the last frame
holds the final world and no decision. Logging is a sink the loop may be
given (``Sink``); everything runs without one.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from research.config import ConfigError, SimConfig
from research.world.dynamics import integrate, limit_velocity
from research.world.geometry import norm, swept_clearance
from research.planners.base import Diagnostics, Observation, Planner
from research.world.scenario import Scenario

OUTCOMES = ("reached", "collision", "timeout", "stuck")


@dataclass(frozen=True)
class Frame:
    """The world at step k and, except for the last frame, the decision taken.

    clearance: min robot-surface to obstacle-surface distance [m] over the
    step that ended at t_k (at k = 0: at t_0); negative means contact.
    """

    step: int
    time: float
    position: np.ndarray  # (2,) [m]
    velocity: np.ndarray  # (2,) [m/s] the robot's velocity on arrival at t_k
    obstacle_centers: np.ndarray  # (N, 2) [m]
    clearance: float
    distance_to_goal: float
    diagnostics: Diagnostics | None
    mode_index: int


class Sink(Protocol):
    """Receives the frames of an episode as they happen (a logger)."""

    def record(self, frame: Frame) -> None: ...

    def close(self, episode: "Episode") -> None: ...


@dataclass(frozen=True)
class Episode:
    """The trajectory of one run, as arrays over frames 0..K (K control steps).

    positions, velocities (K+1, 2); clearance, distance_to_goal, times (K+1,);
    mode_index (K+1,) int (the last frame repeats the last mode);
    compute_us (K,) planner wall time per step [us]; events: (step, mode, reason).
    collision: None, or (step, obstacle index, text) of the contact that ended
    the episode, the text naming the obstacle and the overlap.
    """

    scenario: str
    planner: str
    seed: int
    dt: float
    modes: tuple[str, ...]
    outcome: str
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    clearance: np.ndarray
    distance_to_goal: np.ndarray
    mode_index: np.ndarray
    compute_us: np.ndarray
    events: list[tuple[int, str, str]] = field(default_factory=list)
    collision: tuple[int, int, str] | None = None

    @property
    def steps(self) -> int:
        return int(self.compute_us.shape[0])


def observe(scenario: Scenario, t: float, dt: float, p, v, centers) -> Observation:
    return Observation(
        time=t,
        dt=dt,
        position=p,
        velocity=v,
        radius=scenario.robot_radius,
        max_speed=scenario.max_speed,
        max_accel=scenario.max_accel,
        goal=scenario.goal,
        goal_tolerance=scenario.goal_tolerance,
        obstacle_centers=centers,
        obstacle_radii=scenario.obstacle_radii,
        obstacle_velocities=scenario.obstacle_velocities,
        obstacle_groups=scenario.obstacle_groups,
        bounds=scenario.bounds,
    )


def check_time_step(scenario: Scenario, sim: SimConfig) -> None:
    """Refuse a dt so large that one step crosses an obstacle (tunnelling):
    the robot at max_speed plus the obstacle's own speed must cover less than
    the obstacle's diameter per step, or a planner decides only on either side
    of it. (The swept collision check would still catch the contact.)"""
    if scenario.n_obstacles == 0:
        return
    speeds = scenario.max_speed + np.hypot(*scenario.obstacle_velocities.T)
    ratio = speeds * sim.dt / (2.0 * scenario.obstacle_radii)
    i = int(np.argmax(ratio))
    if ratio[i] >= 1.0:
        limit = float(np.min(2.0 * scenario.obstacle_radii / speeds))
        raise ConfigError(
            f"sim.dt = {sim.dt} s is too large: one step at max_speed covers {speeds[i] * sim.dt:.3f} m relative to "
            f"obstacle {i}, more than its diameter {2 * scenario.obstacle_radii[i]:.3f} m (tunnelling); "
            f"use sim.dt < {limit:.4g} s"
        )


def step_count(scenario: Scenario, sim: SimConfig) -> int:
    """Control steps that fit in max_time; refuses more than sim.max_steps."""
    if not (math.isfinite(sim.dt) and sim.dt > 0.0):
        raise ConfigError(f"sim.dt must be a finite number > 0, got {sim.dt}")
    n = math.ceil(scenario.max_time / sim.dt - 1e-9)
    if n > sim.max_steps:
        raise ConfigError(
            f"scenario.max_time / sim.dt = {scenario.max_time} / {sim.dt} = {n} steps, "
            f"more than sim.max_steps = {sim.max_steps}"
        )
    return n


def simulate(
    scenario: Scenario,
    planner: Planner,
    sim: SimConfig,
    rng: np.random.Generator,
    seed: int = 0,
    sink: Sink | None = None,
) -> Episode:
    """Run one episode to its end and return its trajectory."""
    dt = sim.dt
    n_steps = step_count(scenario, sim)
    mode_of = {m: i for i, m in enumerate(planner.modes)}
    combined = scenario.obstacle_radii + scenario.robot_radius

    p = scenario.start.copy()
    v = scenario.start_velocity.copy()
    centers = scenario.obstacle_centers.copy()

    def clearance_now(p, centers) -> float:
        return float(np.min(norm(p - centers) - combined)) if len(combined) else math.inf

    times, positions, velocities, clear, dist = [0.0], [p], [v], [clearance_now(p, centers)], []
    dist.append(float(np.hypot(*(p - scenario.goal))))
    modes_idx: list[int] = []
    compute_us: list[float] = []
    events: list[tuple[int, str, str]] = []

    state = planner.reset(observe(scenario, 0.0, dt, p, v, centers), rng)
    best_distance, best_time = dist[0], 0.0
    outcome = "timeout"
    collision = None

    for k in range(n_steps):
        t = k * dt
        obs = observe(scenario, t, dt, p, v, centers)
        t0 = time.perf_counter_ns()
        command, state, diag = planner.step(obs, state)
        compute_us.append((time.perf_counter_ns() - t0) * 1e-3)
        mode = mode_of[diag.mode]
        modes_idx.append(mode)
        if diag.event is not None:
            events.append((k, diag.mode, diag.event))
        if sink is not None:
            sink.record(Frame(k, t, p, v, centers, clear[-1], dist[-1], diag, mode))

        v_new = limit_velocity(command, v, scenario.max_speed, scenario.max_accel, dt)
        swept = swept_clearance(p - centers, v_new - scenario.obstacle_velocities, dt, combined)
        p = integrate(p, v_new, dt)
        v = v_new
        centers = integrate(centers, scenario.obstacle_velocities, dt)
        t_next = (k + 1) * dt

        times.append(t_next)
        positions.append(p)
        velocities.append(v)
        clear.append(float(np.min(swept)) if len(swept) else math.inf)
        dist.append(float(np.hypot(*(p - scenario.goal))))

        if clear[-1] < 0.0:
            outcome = "collision"
            i = int(np.argmin(swept))
            kind = "wall disc" if scenario.from_wall[i] else "obstacle"
            collision = (k + 1, i, (
                f"collision with {kind} {i} (radius {scenario.obstacle_radii[i]:.3f} m) during step {k} -> {k + 1} "
                f"(t = {t:.2f} .. {t_next:.2f} s): overlap {-swept[i]:.4f} m, robot speed {np.hypot(*v_new):.3f} m/s"
            ))
            break
        if dist[-1] <= scenario.goal_tolerance:
            outcome = "reached"
            break
        if best_distance - dist[-1] >= sim.stuck_progress:
            best_distance, best_time = dist[-1], t_next
        if not planner.can_escape and t_next - best_time >= sim.stuck_window:
            outcome = "stuck"
            break

    last_mode = modes_idx[-1] if modes_idx else 0
    episode = Episode(
        scenario=scenario.name,
        planner=planner.name,
        seed=seed,
        dt=dt,
        modes=tuple(planner.modes),
        outcome=outcome,
        times=np.array(times),
        positions=np.array(positions),
        velocities=np.array(velocities),
        clearance=np.array(clear),
        distance_to_goal=np.array(dist),
        mode_index=np.array(modes_idx + [last_mode], dtype=np.int64),
        compute_us=np.array(compute_us),
        events=events,
        collision=collision,
    )
    if sink is not None:
        k = episode.steps
        sink.record(
            Frame(k, times[-1], p, v, centers, clear[-1], dist[-1], None, last_mode)
        )
        sink.close(episode)
    return episode
